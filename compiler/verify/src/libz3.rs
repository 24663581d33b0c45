//! The z3 C API, opened the first time a query needs it.
//!
//! grasp does not link libz3: the verifier opens it (`dlopen`) when it first
//! sends a query to z3. A check whose verdicts are all decided without the
//! solver (`fast`, proof by construction), `fmt`, `import`, `run`, the
//! editor server and the front end never load it, and starting the binary
//! does not pay for loading a 23 MB C++ library (1.2 ms per process here).
//!
//! Where the library is: the path in `GRASP_LIBZ3`, else `libz3.so.4` or
//! `libz3.so` (`libz3.dylib` on macOS), found the way the system finds
//! shared libraries. When none opens, or one lacks a function used here,
//! [`api`] says why, and every query is `unknown` with that reason: never
//! verified. With the `linked` feature (the Python extension, so that
//! the wheel carries its libz3) the library is linked as usual instead.
//!
//! The calls are those the `z3` crate's wrappers made before (a
//! reference-counted context without an error handler; every term, solver,
//! model and parameter set held by one reference and released when
//! dropped; the same constructors in the same order), so z3 sees the same
//! history and gives the same models. A call that returns null (an error,
//! since no error handler is set) becomes an `Err` with z3's message.

use std::ffi::{c_char, c_int, c_uint, c_void, CStr, CString};
use std::rc::Rc;
use std::sync::OnceLock;

/// Every z3 handle (context, config, term, symbol, solver, …) is an opaque
/// pointer.
type Raw = *mut c_void;

/// One function pointer per C function used, found in the library opened
/// at run time or, with the `linked` feature, bound by the linker.
macro_rules! api {
    ($($name:ident = $c:ident: fn($($arg:ty),*) $(-> $ret:ty)?;)*) => {
        struct Api {
            /// Kept open for as long as the process runs.
            #[cfg(not(feature = "linked"))]
            _lib: libloading::Library,
            $($name: unsafe extern "C" fn($($arg),*) $(-> $ret)?,)*
        }

        impl Api {
            /// SAFETY: `lib` must be libz3, whose functions have these
            /// signatures (z3_api.h, 4.8 and later).
            #[cfg(not(feature = "linked"))]
            unsafe fn bind(lib: libloading::Library) -> Result<Api, String> {
                $(
                    let symbol = concat!(stringify!($c), "\0");
                    // SAFETY: the caller's promise about `lib`.
                    let $name = unsafe {
                        lib.get::<unsafe extern "C" fn($($arg),*) $(-> $ret)?>(symbol.as_bytes())
                    }
                    .map(|f| *f)
                    .map_err(|e| format!("it has no `{}` ({e})", stringify!($c)))?;
                )*
                Ok(Api { _lib: lib, $($name,)* })
            }

            #[cfg(feature = "linked")]
            fn linked() -> Api {
                #[link(name = "z3")]
                unsafe extern "C" {
                    $(fn $c($(_: $arg),*) $(-> $ret)?;)*
                }
                Api { $($name: $c,)* }
            }
        }
    };
}

api! {
    mk_config = Z3_mk_config: fn() -> Raw;
    del_config = Z3_del_config: fn(Raw);
    set_param_value = Z3_set_param_value: fn(Raw, *const c_char, *const c_char);
    mk_context_rc = Z3_mk_context_rc: fn(Raw) -> Raw;
    del_context = Z3_del_context: fn(Raw);
    set_error_handler = Z3_set_error_handler: fn(Raw, *const c_void);
    get_error_code = Z3_get_error_code: fn(Raw) -> c_int;
    get_error_msg = Z3_get_error_msg: fn(Raw, c_int) -> *const c_char;
    inc_ref = Z3_inc_ref: fn(Raw, Raw);
    dec_ref = Z3_dec_ref: fn(Raw, Raw);
    mk_string_symbol = Z3_mk_string_symbol: fn(Raw, *const c_char) -> Raw;
    mk_bool_sort = Z3_mk_bool_sort: fn(Raw) -> Raw;
    mk_int_sort = Z3_mk_int_sort: fn(Raw) -> Raw;
    mk_real_sort = Z3_mk_real_sort: fn(Raw) -> Raw;
    mk_const = Z3_mk_const: fn(Raw, Raw, Raw) -> Raw;
    mk_true = Z3_mk_true: fn(Raw) -> Raw;
    mk_false = Z3_mk_false: fn(Raw) -> Raw;
    mk_not = Z3_mk_not: fn(Raw, Raw) -> Raw;
    mk_and = Z3_mk_and: fn(Raw, c_uint, *const Raw) -> Raw;
    mk_or = Z3_mk_or: fn(Raw, c_uint, *const Raw) -> Raw;
    mk_implies = Z3_mk_implies: fn(Raw, Raw, Raw) -> Raw;
    mk_iff = Z3_mk_iff: fn(Raw, Raw, Raw) -> Raw;
    mk_ite = Z3_mk_ite: fn(Raw, Raw, Raw, Raw) -> Raw;
    mk_eq = Z3_mk_eq: fn(Raw, Raw, Raw) -> Raw;
    mk_lt = Z3_mk_lt: fn(Raw, Raw, Raw) -> Raw;
    mk_le = Z3_mk_le: fn(Raw, Raw, Raw) -> Raw;
    mk_numeral = Z3_mk_numeral: fn(Raw, *const c_char, Raw) -> Raw;
    mk_int64 = Z3_mk_int64: fn(Raw, i64, Raw) -> Raw;
    mk_int2real = Z3_mk_int2real: fn(Raw, Raw) -> Raw;
    mk_add = Z3_mk_add: fn(Raw, c_uint, *const Raw) -> Raw;
    mk_mul = Z3_mk_mul: fn(Raw, c_uint, *const Raw) -> Raw;
    mk_unary_minus = Z3_mk_unary_minus: fn(Raw, Raw) -> Raw;
    mk_div = Z3_mk_div: fn(Raw, Raw, Raw) -> Raw;
    mk_solver = Z3_mk_solver: fn(Raw) -> Raw;
    mk_solver_for_logic = Z3_mk_solver_for_logic: fn(Raw, Raw) -> Raw;
    solver_inc_ref = Z3_solver_inc_ref: fn(Raw, Raw);
    solver_dec_ref = Z3_solver_dec_ref: fn(Raw, Raw);
    mk_params = Z3_mk_params: fn(Raw) -> Raw;
    params_inc_ref = Z3_params_inc_ref: fn(Raw, Raw);
    params_dec_ref = Z3_params_dec_ref: fn(Raw, Raw);
    params_set_uint = Z3_params_set_uint: fn(Raw, Raw, Raw, c_uint);
    solver_set_params = Z3_solver_set_params: fn(Raw, Raw, Raw);
    solver_assert = Z3_solver_assert: fn(Raw, Raw, Raw);
    solver_assert_and_track = Z3_solver_assert_and_track: fn(Raw, Raw, Raw, Raw);
    solver_push = Z3_solver_push: fn(Raw, Raw);
    solver_pop = Z3_solver_pop: fn(Raw, Raw, c_uint);
    solver_check = Z3_solver_check: fn(Raw, Raw) -> c_int;
    solver_get_unsat_core = Z3_solver_get_unsat_core: fn(Raw, Raw) -> Raw;
    solver_get_assertions = Z3_solver_get_assertions: fn(Raw, Raw) -> Raw;
    solver_get_model = Z3_solver_get_model: fn(Raw, Raw) -> Raw;
    solver_get_reason_unknown = Z3_solver_get_reason_unknown: fn(Raw, Raw) -> *const c_char;
    ast_vector_inc_ref = Z3_ast_vector_inc_ref: fn(Raw, Raw);
    ast_vector_dec_ref = Z3_ast_vector_dec_ref: fn(Raw, Raw);
    ast_vector_size = Z3_ast_vector_size: fn(Raw, Raw) -> c_uint;
    ast_vector_get = Z3_ast_vector_get: fn(Raw, Raw, c_uint) -> Raw;
    ast_to_string = Z3_ast_to_string: fn(Raw, Raw) -> *const c_char;
    model_inc_ref = Z3_model_inc_ref: fn(Raw, Raw);
    model_dec_ref = Z3_model_dec_ref: fn(Raw, Raw);
    model_eval = Z3_model_eval: fn(Raw, Raw, Raw, bool, *mut Raw) -> bool;
    get_numeral_small = Z3_get_numeral_small: fn(Raw, Raw, *mut i64, *mut i64) -> bool;
    get_numeral_decimal_string = Z3_get_numeral_decimal_string: fn(Raw, Raw, c_uint) -> *const c_char;
    get_bool_value = Z3_get_bool_value: fn(Raw, Raw) -> c_int;
    benchmark_to_smtlib_string = Z3_benchmark_to_smtlib_string: fn(
        Raw,
        *const c_char,
        *const c_char,
        *const c_char,
        *const c_char,
        c_uint,
        *const Raw,
        Raw
    ) -> *const c_char;
}

/// The library's names, tried in order after `GRASP_LIBZ3`.
#[cfg(not(feature = "linked"))]
const NAMES: &[&str] = if cfg!(target_os = "macos") {
    &["libz3.dylib", "libz3.4.dylib"]
} else {
    &["libz3.so.4", "libz3.so"]
};

/// The opened library, or why it could not be opened: once per process.
fn api() -> Result<&'static Api, String> {
    static API: OnceLock<Result<Api, String>> = OnceLock::new();
    API.get_or_init(open).as_ref().map_err(Clone::clone)
}

/// Whether z3 can be used here, or why not (a U0001's help says which:
/// `solver::unknown_help`).
pub fn available() -> Result<(), String> {
    api().map(|_| ())
}

#[cfg(feature = "linked")]
fn open() -> Result<Api, String> {
    Ok(Api::linked())
}

#[cfg(not(feature = "linked"))]
fn open() -> Result<Api, String> {
    let mut tried = Vec::new();
    let from_env = std::env::var_os("GRASP_LIBZ3").filter(|p| !p.is_empty());
    let candidates: Vec<std::ffi::OsString> = match from_env {
        Some(path) => vec![path],
        None => NAMES.iter().map(Into::into).collect(),
    };
    for name in &candidates {
        // SAFETY: opening libz3 runs its initialisers, which have no
        // preconditions; a library of that name that is not z3 fails
        // `bind` (or is the user's explicit choice in `GRASP_LIBZ3`).
        match unsafe { libloading::Library::new(name) } {
            // SAFETY: as above: `lib` is libz3.
            Ok(lib) => {
                return unsafe { Api::bind(lib) }
                    .map_err(|e| format!("{} is not a usable libz3: {e}", name.to_string_lossy()))
            }
            Err(e) => tried.push(e.to_string()),
        }
    }
    Err(format!(
        "z3 could not be loaded ({}); install it (Debian: `apt install libz3-4`) or set \
         GRASP_LIBZ3 to the library's path",
        tried.join("; ")
    ))
}

/// A z3 context; every handle made in it keeps it alive.
pub struct Context {
    api: &'static Api,
    raw: Raw,
    real_sort: Raw,
    bool_sort: Raw,
    int_sort: Raw,
}

impl Drop for Context {
    fn drop(&mut self) {
        // SAFETY: `raw` is a context made by `new`, deleted once, after
        // every handle holding it (they hold an `Rc`); the sorts' references
        // are released first.
        unsafe {
            for s in [self.real_sort, self.bool_sort, self.int_sort] {
                (self.api.dec_ref)(self.raw, s);
            }
            (self.api.del_context)(self.raw)
        }
    }
}

/// What a z3 call that failed said.
pub type Error = String;

impl Context {
    /// A fresh context; `timeout_ms`, when given, is its `timeout`
    /// parameter.
    pub fn new(timeout_ms: Option<u64>) -> Result<Rc<Context>, Error> {
        let api = api()?;
        // SAFETY: the calls follow z3_api.h: the config is used once and
        // deleted after the context is made from it.
        unsafe {
            let cfg = (api.mk_config)();
            if cfg.is_null() {
                return Err("z3 could not make a configuration".into());
            }
            if let Some(ms) = timeout_ms {
                let value = CString::new(ms.to_string()).unwrap_or_default();
                (api.set_param_value)(cfg, c"timeout".as_ptr(), value.as_ptr());
            }
            let raw = (api.mk_context_rc)(cfg);
            (api.del_config)(cfg);
            if raw.is_null() {
                return Err("z3 could not make a context".into());
            }
            (api.set_error_handler)(raw, std::ptr::null());
            let ctx = Context {
                api,
                raw,
                real_sort: (api.mk_real_sort)(raw),
                bool_sort: (api.mk_bool_sort)(raw),
                int_sort: (api.mk_int_sort)(raw),
            };
            for s in [ctx.real_sort, ctx.bool_sort, ctx.int_sort] {
                (api.inc_ref)(raw, s);
            }
            Ok(Rc::new(ctx))
        }
    }

    /// The error of the last call, as z3 words it.
    fn error(&self, what: &str) -> Error {
        // SAFETY: reading the context's error state.
        let msg = unsafe {
            let code = (self.api.get_error_code)(self.raw);
            string((self.api.get_error_msg)(self.raw, code))
        };
        format!(
            "z3 could not {what}: {}",
            msg.unwrap_or_else(|| "no message".into())
        )
    }

    fn symbol(&self, name: &str) -> Result<Raw, Error> {
        let c = CString::new(name).map_err(|_| format!("the name `{name}` holds a NUL byte"))?;
        // SAFETY: a valid context and a NUL-terminated string (copied by z3).
        let s = unsafe { (self.api.mk_string_symbol)(self.raw, c.as_ptr()) };
        if s.is_null() {
            return Err(self.error("make a symbol"));
        }
        Ok(s)
    }
}

/// A term of the context (a Boolean or a real; the encoder keeps them
/// apart), holding one reference.
pub struct Ast {
    ctx: Rc<Context>,
    raw: Raw,
}

impl Clone for Ast {
    fn clone(&self) -> Ast {
        // SAFETY: `raw` is a live term of `ctx`.
        unsafe { (self.ctx.api.inc_ref)(self.ctx.raw, self.raw) };
        Ast {
            ctx: self.ctx.clone(),
            raw: self.raw,
        }
    }
}

impl Drop for Ast {
    fn drop(&mut self) {
        // SAFETY: releases the reference taken when this handle was made.
        unsafe { (self.ctx.api.dec_ref)(self.ctx.raw, self.raw) }
    }
}

fn string(p: *const c_char) -> Option<String> {
    if p.is_null() {
        return None;
    }
    // SAFETY: z3 returns NUL-terminated strings valid until its next call;
    // this copies at once.
    Some(unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned())
}

/// The term constructors, each a z3 call on terms of one context.
impl Context {
    fn wrap(self: &Rc<Self>, raw: Raw, what: &str) -> Result<Ast, Error> {
        if raw.is_null() {
            return Err(self.error(what));
        }
        // SAFETY: `raw` is a term z3 just returned.
        unsafe { (self.api.inc_ref)(self.raw, raw) };
        Ok(Ast {
            ctx: self.clone(),
            raw,
        })
    }

    /// `Z3_mk_true` or `Z3_mk_false`: the Boolean constant `v`.
    pub fn bool_const(self: &Rc<Self>, v: bool) -> Result<Ast, Error> {
        // SAFETY: a valid context.
        let raw = unsafe {
            if v {
                (self.api.mk_true)(self.raw)
            } else {
                (self.api.mk_false)(self.raw)
            }
        };
        self.wrap(raw, "make a constant")
    }

    /// `Z3_mk_const` of the symbol `name` and the Bool sort: a Boolean variable.
    pub fn bool_var(self: &Rc<Self>, name: &str) -> Result<Ast, Error> {
        let s = self.symbol(name)?;
        // SAFETY: a symbol and a sort of this context.
        let raw = unsafe { (self.api.mk_const)(self.raw, s, self.bool_sort) };
        self.wrap(raw, "make a variable")
    }

    /// `Z3_mk_const` of the symbol `name` and the Real sort: a real variable.
    pub fn real_var(self: &Rc<Self>, name: &str) -> Result<Ast, Error> {
        let s = self.symbol(name)?;
        // SAFETY: a symbol and a sort of this context.
        let raw = unsafe { (self.api.mk_const)(self.raw, s, self.real_sort) };
        self.wrap(raw, "make a variable")
    }

    /// The rational `num / den` (decimal integers).
    pub fn rational(self: &Rc<Self>, num: &str, den: &str) -> Result<Ast, Error> {
        let text = CString::new(format!("{num} / {den}"))
            .map_err(|_| "a numeral holds a NUL byte".to_string())?;
        // SAFETY: a NUL-terminated numeral and a sort of this context.
        let raw = unsafe { (self.api.mk_numeral)(self.raw, text.as_ptr(), self.real_sort) };
        self.wrap(raw, "read a numeral")
    }

    /// The real 0, as the integer 0 made real.
    pub fn real_zero(self: &Rc<Self>) -> Result<Ast, Error> {
        // SAFETY: a sort of this context, then a term just made.
        let int = self.wrap(
            unsafe { (self.api.mk_int64)(self.raw, 0, self.int_sort) },
            "make 0",
        )?;
        let raw = unsafe { (self.api.mk_int2real)(self.raw, int.raw) };
        self.wrap(raw, "make 0")
    }

    /// `Z3_mk_not` of `a`: its negation.
    pub fn not(self: &Rc<Self>, a: &Ast) -> Result<Ast, Error> {
        // SAFETY: a term of this context.
        let raw = unsafe { (self.api.mk_not)(self.raw, a.raw) };
        self.wrap(raw, "make `not`")
    }

    /// `Z3_mk_unary_minus` of `a`: its arithmetic negation, `-a`.
    pub fn unary_minus(self: &Rc<Self>, a: &Ast) -> Result<Ast, Error> {
        // SAFETY: a term of this context.
        let raw = unsafe { (self.api.mk_unary_minus)(self.raw, a.raw) };
        self.wrap(raw, "make `-`")
    }

    fn nary(
        self: &Rc<Self>,
        f: unsafe extern "C" fn(Raw, c_uint, *const Raw) -> Raw,
        xs: &[Ast],
        what: &str,
    ) -> Result<Ast, Error> {
        let raws: Vec<Raw> = xs.iter().map(|x| x.raw).collect();
        let n =
            c_uint::try_from(raws.len()).map_err(|_| format!("too many operands for {what}"))?;
        // SAFETY: `n` terms of this context, alive for the call.
        let raw = unsafe { f(self.raw, n, raws.as_ptr()) };
        self.wrap(raw, what)
    }

    /// `Z3_mk_and` of `xs`: their conjunction.
    pub fn and(self: &Rc<Self>, xs: &[Ast]) -> Result<Ast, Error> {
        self.nary(self.api.mk_and, xs, "make `and`")
    }

    /// `Z3_mk_or` of `xs`: their disjunction.
    pub fn or(self: &Rc<Self>, xs: &[Ast]) -> Result<Ast, Error> {
        self.nary(self.api.mk_or, xs, "make `or`")
    }

    /// `Z3_mk_add` of `xs`: their sum.
    pub fn add(self: &Rc<Self>, xs: &[Ast]) -> Result<Ast, Error> {
        self.nary(self.api.mk_add, xs, "make `+`")
    }

    /// `Z3_mk_mul` of `xs`: their product.
    pub fn mul(self: &Rc<Self>, xs: &[Ast]) -> Result<Ast, Error> {
        self.nary(self.api.mk_mul, xs, "make `*`")
    }

    fn binary(
        self: &Rc<Self>,
        f: unsafe extern "C" fn(Raw, Raw, Raw) -> Raw,
        a: &Ast,
        b: &Ast,
        what: &str,
    ) -> Result<Ast, Error> {
        // SAFETY: two terms of this context.
        let raw = unsafe { f(self.raw, a.raw, b.raw) };
        self.wrap(raw, what)
    }

    /// `Z3_mk_implies` of `a` and `b`: `a` implies `b`.
    pub fn implies(self: &Rc<Self>, a: &Ast, b: &Ast) -> Result<Ast, Error> {
        self.binary(self.api.mk_implies, a, b, "make `->`")
    }

    /// `Z3_mk_iff` of `a` and `b`: `a` if and only if `b`.
    pub fn iff(self: &Rc<Self>, a: &Ast, b: &Ast) -> Result<Ast, Error> {
        self.binary(self.api.mk_iff, a, b, "make `<->`")
    }

    /// `Z3_mk_eq` of `a` and `b`: `a = b`.
    pub fn eq(self: &Rc<Self>, a: &Ast, b: &Ast) -> Result<Ast, Error> {
        self.binary(self.api.mk_eq, a, b, "make `==`")
    }

    /// `Z3_mk_lt` of `a` and `b`: `a < b`.
    pub fn lt(self: &Rc<Self>, a: &Ast, b: &Ast) -> Result<Ast, Error> {
        self.binary(self.api.mk_lt, a, b, "make `<`")
    }

    /// `Z3_mk_le` of `a` and `b`: `a <= b`.
    pub fn le(self: &Rc<Self>, a: &Ast, b: &Ast) -> Result<Ast, Error> {
        self.binary(self.api.mk_le, a, b, "make `<=`")
    }

    /// `Z3_mk_div` of `a` and `b`: `a / b`.
    pub fn div(self: &Rc<Self>, a: &Ast, b: &Ast) -> Result<Ast, Error> {
        self.binary(self.api.mk_div, a, b, "make `/`")
    }

    /// `Z3_mk_ite` of `c`, `a` and `b`: if `c` then `a` else `b`.
    pub fn ite(self: &Rc<Self>, c: &Ast, a: &Ast, b: &Ast) -> Result<Ast, Error> {
        // SAFETY: three terms of this context.
        let raw = unsafe { (self.api.mk_ite)(self.raw, c.raw, a.raw, b.raw) };
        self.wrap(raw, "make an if-then-else")
    }
}

/// The result of a check.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sat {
    /// `Z3_L_TRUE`: the assertions are satisfiable.
    Sat,
    /// `Z3_L_FALSE`: the assertions are unsatisfiable.
    Unsat,
    /// `Z3_L_UNDEF`: z3 could not decide (a timeout, say; see [`Solver::reason_unknown`]).
    Unknown,
}

/// A solver of a context.
pub struct Solver {
    ctx: Rc<Context>,
    raw: Raw,
}

impl Drop for Solver {
    fn drop(&mut self) {
        // SAFETY: releases the reference taken in `new`.
        unsafe { (self.ctx.api.solver_dec_ref)(self.ctx.raw, self.raw) }
    }
}

impl Solver {
    /// A solver for `logic`, or z3's default solver where z3 does not know
    /// the logic.
    pub fn new(ctx: &Rc<Context>, logic: &str) -> Result<Solver, Error> {
        let s = ctx.symbol(logic)?;
        let api = ctx.api;
        // SAFETY: a symbol of this context; the fallback needs nothing.
        let mut raw = unsafe { (api.mk_solver_for_logic)(ctx.raw, s) };
        if raw.is_null() {
            raw = unsafe { (api.mk_solver)(ctx.raw) };
        }
        if raw.is_null() {
            return Err(ctx.error("make a solver"));
        }
        // SAFETY: a solver z3 just returned.
        unsafe { (api.solver_inc_ref)(ctx.raw, raw) };
        Ok(Solver {
            ctx: ctx.clone(),
            raw,
        })
    }

    /// Sets unsigned parameters (`arith.solver`, `timeout`) in one
    /// parameter set.
    pub fn set_params(&self, params: &[(&str, u32)]) -> Result<(), Error> {
        let (api, c) = (self.ctx.api, self.ctx.raw);
        // SAFETY: a parameter set made, filled, given to the solver and
        // released, all in this context.
        unsafe {
            let p = (api.mk_params)(c);
            if p.is_null() {
                return Err(self.ctx.error("make parameters"));
            }
            (api.params_inc_ref)(c, p);
            let mut result = Ok(());
            for (k, v) in params {
                match self.ctx.symbol(k) {
                    Ok(s) => (api.params_set_uint)(c, p, s, *v),
                    Err(e) => result = Err(e),
                }
            }
            (api.solver_set_params)(c, self.raw, p);
            (api.params_dec_ref)(c, p);
            result
        }
    }

    /// `Z3_solver_assert` of `a`: asserts it, untracked.
    pub fn assert(&self, a: &Ast) {
        // SAFETY: a term of this solver's context.
        unsafe { (self.ctx.api.solver_assert)(self.ctx.raw, self.raw, a.raw) }
    }

    /// Asserts `a` tracked by the Boolean constant `label`.
    pub fn assert_and_track(&self, a: &Ast, label: &str) -> Result<(), Error> {
        let p = self.ctx.bool_var(label)?;
        // SAFETY: two terms of this solver's context.
        unsafe { (self.ctx.api.solver_assert_and_track)(self.ctx.raw, self.raw, a.raw, p.raw) };
        Ok(())
    }

    /// `Z3_solver_push`: opens a scope that [`Solver::pop`] closes.
    pub fn push(&self) {
        // SAFETY: a live solver.
        unsafe { (self.ctx.api.solver_push)(self.ctx.raw, self.raw) }
    }

    /// `Z3_solver_pop` of one scope: drops what was asserted since the last [`Solver::push`].
    pub fn pop(&self) {
        // SAFETY: a live solver, after a `push`.
        unsafe { (self.ctx.api.solver_pop)(self.ctx.raw, self.raw, 1) }
    }

    /// `Z3_solver_check` of the assertions: whether they are satisfiable.
    pub fn check(&self) -> Sat {
        // SAFETY: a live solver.
        match unsafe { (self.ctx.api.solver_check)(self.ctx.raw, self.raw) } {
            1 => Sat::Sat,
            -1 => Sat::Unsat,
            _ => Sat::Unknown,
        }
    }

    /// `Z3_solver_get_reason_unknown`: why the last check was `unknown`; `None` when z3
    /// gives no text.
    pub fn reason_unknown(&self) -> Option<String> {
        // SAFETY: a live solver; the string is copied at once.
        string(unsafe { (self.ctx.api.solver_get_reason_unknown)(self.ctx.raw, self.raw) })
    }

    /// Runs `f` on the items of a vector z3 just returned, holding the
    /// vector (and so its items) meanwhile.
    fn with_vector<T>(&self, v: Raw, f: impl FnOnce(&[Raw]) -> T) -> Option<T> {
        let (api, c) = (self.ctx.api, self.ctx.raw);
        if v.is_null() {
            return None;
        }
        // SAFETY: a vector z3 just returned, held while `f` reads it.
        unsafe {
            (api.ast_vector_inc_ref)(c, v);
            let n = (api.ast_vector_size)(c, v);
            let items: Vec<Raw> = (0..n).map(|i| (api.ast_vector_get)(c, v, i)).collect();
            let out = f(&items);
            (api.ast_vector_dec_ref)(c, v);
            Some(out)
        }
    }

    /// The names of the tracking literals of the last unsat check's core.
    pub fn unsat_core(&self) -> Vec<String> {
        let (api, c) = (self.ctx.api, self.ctx.raw);
        // SAFETY: a live solver; each literal is printed (and copied) while
        // the vector holds it.
        let v = unsafe { (api.solver_get_unsat_core)(c, self.raw) };
        self.with_vector(v, |items| {
            items
                .iter()
                .filter_map(|&raw| string(unsafe { (api.ast_to_string)(c, raw) }))
                .collect()
        })
        .unwrap_or_default()
    }

    /// The solver's assertions as an SMT-LIB benchmark (what the `z3`
    /// crate's `Solver::to_smt2` printed: the last assertion is the
    /// formula, the others its assumptions).
    pub fn to_smt2(&self) -> String {
        let (api, c) = (self.ctx.api, self.ctx.raw);
        // SAFETY: a live solver; its assertions are held by the vector
        // while printed, and the text is copied at once.
        let v = unsafe { (api.solver_get_assertions)(c, self.raw) };
        self.with_vector(v, |items| unsafe {
            let (formula, rest) = match items.split_last() {
                Some((last, rest)) => (*last, rest),
                None => ((api.mk_true)(c), items),
            };
            string((api.benchmark_to_smtlib_string)(
                c,
                c"benchmark generated from rust API".as_ptr(),
                c"".as_ptr(),
                c"unknown".as_ptr(),
                c"".as_ptr(),
                c_uint::try_from(rest.len()).unwrap_or(0),
                rest.as_ptr(),
                formula,
            ))
        })
        .flatten()
        .unwrap_or_default()
    }

    /// The model of the last satisfiable check.
    pub fn model(&self) -> Option<Model> {
        let (api, c) = (self.ctx.api, self.ctx.raw);
        // SAFETY: a live solver after `sat`.
        let raw = unsafe { (api.solver_get_model)(c, self.raw) };
        if raw.is_null() {
            return None;
        }
        // SAFETY: a model z3 just returned.
        unsafe { (api.model_inc_ref)(c, raw) };
        Some(Model {
            ctx: self.ctx.clone(),
            raw,
        })
    }
}

/// A model: values of the variables.
pub struct Model {
    ctx: Rc<Context>,
    raw: Raw,
}

impl Drop for Model {
    fn drop(&mut self) {
        // SAFETY: releases the reference taken in `Solver::model`.
        unsafe { (self.ctx.api.model_dec_ref)(self.ctx.raw, self.raw) }
    }
}

impl Model {
    /// The value of `t`, with model completion.
    fn eval(&self, t: &Ast) -> Option<Ast> {
        let mut out: Raw = std::ptr::null_mut();
        // SAFETY: a term and a model of this context.
        let ok =
            unsafe { (self.ctx.api.model_eval)(self.ctx.raw, self.raw, t.raw, true, &mut out) };
        if !ok {
            return None;
        }
        self.ctx.wrap(out, "evaluate a term").ok()
    }

    /// A real variable's value: its decimal approximation and, when it is a
    /// fraction of 64-bit integers, that fraction.
    pub fn real(&self, var: &Ast) -> (f64, Option<(i64, i64)>) {
        let Some(v) = self.eval(var) else {
            return (0.0, None);
        };
        let (api, c) = (self.ctx.api, self.ctx.raw);
        let (mut num, mut den) = (0i64, 0i64);
        // SAFETY: a numeral of this context; the string is copied at once.
        let small = unsafe { (api.get_numeral_small)(c, v.raw, &mut num, &mut den) };
        let text = string(unsafe { (api.get_numeral_decimal_string)(c, v.raw, 17) });
        // z3 marks a decimal it cut short with a trailing `?`.
        let approx = text
            .as_deref()
            .map(|s| s.trim_end_matches('?'))
            .and_then(|s| s.parse::<f64>().ok())
            .unwrap_or(0.0);
        (approx, small.then_some((num, den)))
    }

    /// A Boolean variable's value.
    pub fn bool(&self, var: &Ast) -> Option<bool> {
        let v = self.eval(var)?;
        // SAFETY: a term of this context.
        match unsafe { (self.ctx.api.get_bool_value)(self.ctx.raw, v.raw) } {
            1 => Some(true),
            -1 => Some(false),
            _ => None,
        }
    }
}
