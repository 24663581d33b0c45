//! The stable diagnostic codes, their severities and their long
//! explanations (`grasp explain CODE`).
//!
//! Groups: `E01xx` syntax and import, `E02xx` names and types, `E03xx`
//! preconditions, `E04xx` spatial consistency and the scene, `E05xx`
//! plan–code consistency, `E06xx` demonstrations, `E07xx` a plan against
//! its demonstration. Warnings use the same hundreds: `W01xx` input read
//! leniently, `W02xx` names, scenes and files, `W0401` a placement that
//! lands on another object, `W05xx` code or preconditions right only in
//! this scene, `W0701` a demonstration not fully compared. `U0001` is "not
//! verified". A code, once published, keeps its meaning; retired codes are
//! not reused.

use crate::diagnostic::Severity;

/// The stage of the pipeline a finding comes from: the hundreds of its
/// code. What repair, the suite's detection table and the tests read,
/// instead of the code's text.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Stage {
    /// `E01xx`/`W01xx`: reading the input (syntax, JSON, importers).
    Syntax,
    /// `E02xx`/`W02xx`: names, types, declarations, the file as a whole.
    Names,
    /// `E03xx`: preconditions of plan steps.
    Preconditions,
    /// `E04xx`/`W04xx`: spatial consistency and the scene.
    Spatial,
    /// `E05xx`/`W05xx`: the code against the plan.
    PlanCode,
    /// `E06xx`: demonstrations.
    Demo,
    /// `E07xx`/`W07xx`: a plan against the demonstration that specifies it.
    Specification,
    /// `U0001`: not verified.
    Unverified,
}

impl Stage {
    /// The front end's findings (syntax, import, names, types): the file is
    /// not the program it was meant to be.
    pub fn is_front_end(self) -> bool {
        matches!(self, Stage::Syntax | Stage::Names)
    }
}

macro_rules! codes {
    ($( $variant:ident = $code:literal, $sev:ident, $title:literal, $explain:literal; )*) => {
        /// A stable diagnostic code.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
        pub enum Code { $( #[doc = concat!("`", $code, "`: ", $title, ".")] $variant, )* }

        impl Code {
            /// Every code, in the order declared.
            pub const ALL: &'static [Code] = &[ $( Code::$variant, )* ];

            /// The code as printed: `E0101`.
            pub fn as_str(self) -> &'static str {
                match self { $( Code::$variant => $code, )* }
            }

            /// The severity a diagnostic with this code starts with.
            pub fn severity(self) -> Severity {
                match self { $( Code::$variant => Severity::$sev, )* }
            }

            /// The stage the code belongs to (the hundreds of its number).
            pub fn stage(self) -> Stage {
                match self.as_str().get(1..3) {
                    Some("01") => Stage::Syntax,
                    Some("02") => Stage::Names,
                    Some("03") => Stage::Preconditions,
                    Some("04") => Stage::Spatial,
                    Some("05") => Stage::PlanCode,
                    Some("06") => Stage::Demo,
                    Some("07") => Stage::Specification,
                    _ => Stage::Unverified,
                }
            }

            /// One line: what the code means.
            pub fn title(self) -> &'static str {
                match self { $( Code::$variant => $title, )* }
            }

            /// The long explanation with an example, as `grasp explain` prints it.
            pub fn explanation(self) -> &'static str {
                match self { $( Code::$variant => $explain, )* }
            }

            /// The code written `s`, ignoring case and surrounding whitespace
            /// (`e0101` is `E0101`); `None` if no code is written so.
            pub fn parse(s: &str) -> Option<Code> {
                let s = s.trim().to_ascii_uppercase();
                Code::ALL.iter().copied().find(|c| c.as_str() == s)
            }
        }
    };
}

codes! {
    Syntax = "E0101", Error, "syntax error",
"The text does not follow the grammar of grasp. The message says what the
parser expected at the marked position, in words.

Example:

    plan {
      1: pick red_block
      2 place red_block top blue_block   // `:` missing after the step number
    }

Fix: write `2: place red_block top blue_block`.";

    InvalidUtf8 = "E0102", Error, "file is not valid UTF-8",
"grasp sources and task files are UTF-8 text. The marked bytes are not
UTF-8: a byte that never occurs in UTF-8, a character the next byte does not
continue, a stray continuation byte, or a character cut off by the end of
the file (a binary file, or text saved in Latin-1 or UTF-16). Re-save the
file as UTF-8.";

    EmptyInput = "E0103", Error, "empty input",
"The file contains no program: it is empty or holds only whitespace and
comments. A grasp program has at least one item (`scene`, `plan`, `code`,
`demo`, or a declaration); a task JSON file has at least an object.";

    TooDeep = "E0104", Error, "nesting too deep",
"Brackets, operators or JSON values are nested more deeply than grasp
accepts (32 levels for source and primitive code, 128 for JSON). No real task program needs
this much nesting; the file is probably generated wrongly. The marked
position is where the limit was crossed.";

    BadLiteral = "E0105", Error, "invalid literal",
"A number or string literal cannot be read: a step number too large, a number
that is not finite (in grasp source or in a JSON file), or an unknown escape in a string (grasp strings know
`\\\"`, `\\\\`, `\\n` and `\\t`).

Example:

    scene { a: block { at: (1e999, 0, 0) } }   // not a finite number";

    JsonSyntax = "E0110", Error, "invalid JSON",
"The task file is not valid JSON. The marked position is the first place where
the text stops being JSON; the message says what was expected there.";

    JsonShape = "E0111", Error, "JSON of the wrong shape",
"The file is valid JSON but not a task in the expected format: a required
field is missing, or a field has the wrong type. For a LongVIL task file the
fields are `id`, `object_list` (list of names), `positions`
(`{name: {x, y, z}}`), `action_sequences` (list of call strings such as
`\"pick('green cuboid')\"`) and `code` (list of code lines, or one string per
step).

Example:

    { \"object_list\": \"green cuboid\" }   // must be a list: [\"green cuboid\"]";

    CodeSyntax = "E0112", Error, "invalid primitive code",
"A line of imported primitive code (the Python-like code a model writes) does
not parse. grasp reads a small subset of Python: assignments `name = expr`,
calls `f(arg, ...)`, string and number literals, names and comments. It never
executes the code.

Example:

    \"moveto(green_cuboid_pos\"      // `)` missing";

    CodeUnsupported = "E0113", Error, "unsupported construct in primitive code",
"The imported code uses Python that is outside the subset grasp checks: loops,
conditionals, function definitions, imports, attribute access, arithmetic.
Primitive programs in LongVIL are straight-line sequences of primitive calls;
write the steps out.

Example:

    \"for o in objects: pick()\"   // write one step per object";

    BadAction = "E0114", Error, "invalid plan action",
"An entry of a plan (`action_sequences` in a LongVIL task) is not one of the
plan actions with the right arguments. LongVIL writes `pick('obj')`,
`place('reference', 'direction')` (the held object is implicit),
`open('obj')` and `close('obj')`.

Example:

    \"place('blue box')\"   // the direction is missing: place('blue box', 'into')";

    UnknownName = "E0201", Error, "unknown name",
"A name in a plan, code or demo does not refer to an object of the scene, a
variable bound earlier with `let`, or a relation. The help lists the closest
known names.

Example:

    scene { red_block: block { at: (0.4, 0.0, 0.03) } }
    code { step 1 { moveto(getpos(red_blok)); pick() } }   // did you mean `red_block`?";

    UnknownKind = "E0202", Error, "unknown object kind",
"An object is declared with a kind that neither the standard library nor the
file declares. Declare it with `kind name { ... }` or use a known kind
(`block`, `cube`, `cuboid`, `cylinder`, `hexagonalprism`, `triangularprism`,
`box`, `drawer`, `banana`, `carrot`, ...).

Example:

    kind sponge { size: (0.09, 0.06, 0.03) }
    scene { s: sponge { at: (0.4, 0.1, 0.015) } }";

    UnknownRelation = "E0203", Error, "unknown relation",
"A plan step or a `getpos` call names a spatial relation that is not
declared. The standard relations are `left`, `right`, `front`, `behind`,
`on_top_of` (alias `top`) and `into`.

Example:

    1: place red_block above blue_block   // did you mean `top`?";

    UnknownCallable = "E0204", Error, "unknown action, primitive or function",
"A plan step names an action, or code calls a primitive, that is not declared.
Plan actions are `pick`, `place`, `open`, `close`; primitives are `getpos`,
`moveto`, `pick`, `place`, `open`, `close` (with `use std::tabletop`).

Example:

    code { step 1 { move_to(getpos(red_block)) } }   // did you mean `moveto`?";

    UnknownPredicate = "E0205", Error, "unknown predicate",
"A declaration (a precondition, an effect, an axiom, a relation's definition)
uses a predicate or function that is not declared. In declarations every
predicate must be known; only `demo` blocks accept new predicates (an open
vocabulary, as Video2Demo's models write them).";

    Duplicate = "E0206", Error, "defined twice",
"An object, kind, relation, action, primitive, predicate, plan step or code
step is defined twice. Object names are compared with spaces and underscores
treated alike, so `\"green cuboid\"` and `green_cuboid` are the same object.
In a JSON file, a key given twice in one object is reported the same way (the
first one is used).";

    Arity = "E0207", Error, "wrong number of arguments",
"A call or plan step has more or fewer arguments than its declaration.

Example:

    1: place red_block blue_block   // place takes an object, a relation and a reference";

    TypeMismatch = "E0208", Error, "mismatched types",
"An argument has the wrong type: an object where a position is expected, a
relation where an object is expected, a number in a formula where a truth
value is expected, or an object of a kind the parameter does not accept.

Example:

    code { step 1 { moveto(red_block) } }   // moveto takes a position: moveto(getpos(red_block))";

    StepMismatch = "E0209", Error, "plan and code steps do not line up",
"Every plan step needs a code step with the same number and every code step a
plan step. A step without a counterpart is reported at the step that has one.

Example:

    plan { 1: pick a  2: place a top b }
    code { step 1 { moveto(getpos(a)); pick() } }   // step 2 has no code";

    StepOrder = "E0210", Error, "steps out of order",
"Plan steps, code steps and demo timesteps are numbered 1, 2, 3, ... in order,
without gaps or repeats.";

    BadAttribute = "E0211", Error, "unknown or ill-typed attribute",
"An object or kind has an attribute grasp does not know, or a known attribute
with a value of the wrong form. Object attributes: `at: (x, y, z)` (metres,
the centre of the object), `size: (x, y, z)`, `color: name`, `open`,
`closed`, `mass: kg`. Kind attributes: `size`, `mass`, `interior`, and flags
(`stackable`, `graspable`, `container`, `openable`, or your own).

Example:

    scene { a: block { position: (0.4, 0, 0.03) } }   // did you mean `at`?";

    UnknownModule = "E0212", Error, "unknown module",
"A `use` names a module that does not exist. The standard library has
`std::tabletop` (LongVIL's kinds, relations, actions and primitives) and
`std::video2demo` (the Video2Demo predicate vocabulary and its axioms).";

    ArityConflict = "E0213", Error, "predicate used with different numbers of arguments",
"In a `demo`, a predicate outside the declared vocabulary takes its arity from
its first use; a later use with another number of arguments is an error,
since it cannot be the same predicate.";

    KindCycle = "E0214", Error, "kind inherits from itself",
"A kind's chain of parents comes back to the kind itself.

Example:

    kind a: b {}
    kind b: a {}";

    BadClause = "E0215", Error, "unknown or misplaced clause",
"A declaration body contains a clause it does not take. Relations take
`target:`, `holds:` and `requires:`; actions and primitives take `pre:` and
`effect:`. Each clause appears at most once (`holds:`, `target:`) or collects
a list (`pre:`, `effect:`, `requires:`).";

    UnusedVariable = "W0201", Warning, "unused variable",
"A `let` binding is never used. It is harmless, but in generated code it
often means the code computed a target and then moved somewhere else.

Example:

    step 2 { let target = getpos(b, top); moveto(getpos(b, left)); place() }";

    NothingToCheck = "W0203", Warning, "nothing to check",
"The file checks, but there is nothing in it to verify or run: no plan step,
no code step and no demonstration timestep that says anything (only `use`
lines, declarations or a scene — or an empty `plan {}`, a task file with
empty lists). A scene on its own is still checked for overlaps, the
workspace and the table. A file of declarations meant as a library is used
from another file.

Example:

    use std::tabletop
    plan {}";

    Unplanned = "W0202", Warning, "code without a plan",
"The file has code but no plan (or a plan but no code). The checker can only
compare the two when both are present.";

    PositionSet = "W0204", Warning, "position set by the world",
"The world places objects of this kind itself, whatever the scene says, and
the scene gives another position: `std::longvil` loads every drawer at
(0.5, -0.35, 0) (its kind says `fixed_at`) and every box on the table
(`fixed_z: 0`), as LongVIL's simulator does. The warning names the position
used; the one written is ignored. A height up to 0.03 m above the fixed one
is LongVIL's spawn height (its task files write z = 0.03 for every object)
and is read without a warning.

Example:

    use std::longvil
    scene { d: drawer { at: (0.1, -0.5, 0) } }";

    DemoInconsistent = "E0601", Error, "inconsistent demonstration state",
"The facts of one state of a demonstration (the `start:` or the `end:` of a
timestep) contradict the vocabulary's axioms: a hand that holds the scissors
and is empty, a drawer both open and closed, an object left of itself. The
labels point at the facts that clash (an unsat core).

Example:

    t 1 { start: human_is_holding(scissors), hand_is_empty() }";

    DemoDiscontinuous = "E0602", Error, "demonstration states do not connect",
"`end` of timestep t and `start` of timestep t+1 describe the same instant,
so together they must be consistent. The labels show the facts of the two
timesteps that contradict each other.

Example:

    t 1 { end: is_open(drawer) }
    t 2 { start: is_closed(drawer) }";

    DemoEffect = "E0603", Error, "end state contradicts the action's effect",
"The action of a timestep has a declared effect (in `std::video2demo` or the
file) that the timestep's `end:` state contradicts.

Example:

    t 1 { action: open(drawer)  end: is_closed(drawer) }";

    DemoPrecondition = "E0604", Error, "action precondition contradicted by the start state",
"The action of a timestep has a declared precondition that the timestep's
`start:` state contradicts.

Example:

    t 1 { start: hand_is_empty()  action: place_down(cup) }   // place_down needs human_is_holding(cup)";

    DemoSceneMismatch = "E0605", Error, "demonstration does not start from the task's scene",
"A demonstration given as the plan's specification (`grasp check TASK --demo
DEMO`, or a `demo` in the task's file) starts with a fact that is false in
the task's scene: a relation between two objects that do not stand so, a
drawer shown open that the scene has closed. The demonstration is then not
used as the specification (it is of another scene, or it misread this one),
and no E07 finding is made from it.

Example:

    scene { a: cube { at: (0.4, 0.1, 0.03) }  b: cube { at: (0.4, -0.1, 0.03) } }
    demo { t 1 { start: is_right_of(a, b) } }   // a is left of b (+y)";

    DemoActionMismatch = "E0701", Error, "plan step does another action than the demonstration",
"The plan's step and the demonstration's timestep it is aligned with do
different things: another action, or the same action on another object.
Timesteps are aligned with steps by edit distance; a timestep corresponds to
a step when the step brings about the action's declared effect on the hand
and on the objects' states (`pick_up(x)` makes `human_is_holding(x)` true,
read in the world as `holding(x)`) and the action's first entity is the
step's first object. The secondary label is the demonstrated action.

Example:

    plan { 1: pick b }
    demo { t 1 { action: pick_up(a) } }";

    DemoStateMismatch = "E0702", Error, "plan state contradicts the demonstration",
"After a plan step, a fact the demonstration observes at the corresponding
timestep (its `end:`, and where its action put something) does not hold in
the plan's state. The plan's states are its ideal execution in the task's
own scene; the demonstration's words are read in the world through its
definitions (`is_left_of(a, b)` is `left(a, b)` in `std::tabletop` and
`std::longvil`) and the vocabulary's axioms (converses, synonyms). Facts the
demonstration does not state are no error: only what it observes is
compared. The message names the first contradicted fact and what holds
instead; the labels point at the others.

Example:

    plan { 1: pick a  2: place a right b }
    demo { t 2 { action: place_down(a)  end: is_left_of(a, b) } }";

    DemoStepMissing = "E0703", Error, "the plan skips a demonstrated action",
"A timestep of the demonstration has an action that no plan step
corresponds to: the plan leaves out something the human did, or ends before
the demonstration does. The secondary label is the plan step after which it
was expected.

Example:

    plan { 1: pick a }
    demo { t 1 { action: pick_up(a) }  t 2 { action: place_down(a) } }";

    DemoStepExtra = "E0704", Error, "plan step the demonstration does not do",
"A plan step corresponds to no timestep of the demonstration: the plan does
something the human did not.

Example:

    plan { 1: open d  2: pick a }
    demo { t 1 { action: pick_up(a) } }";

    DemoNotCompared = "W0701", Warning, "demonstration not fully compared with the plan",
"Some of a demonstration's facts could not be compared with the plan: their
predicate has no meaning in the task's world (`is_on(tap)`; the world defines
the demonstration words it can evaluate, see `std::tabletop`), or they name
an entity that is not an object of the scene (`counter`). Or the plan's
states are not known from some step on (a step the verifier does not model),
or the scene gives no positions. What is not compared is neither right nor
wrong; the warning lists it.

Example:

    demo { t 1 { action: pick_up(a)  end: is_on_top_of(a, counter) } }";

    Precondition = "E0301", Error, "precondition does not hold",
"The state before a plan step does not satisfy the preconditions of its
action (from the action's `pre:` in the stdlib or the file, and the
`requires:` of the relation a `place` establishes): picking with a full hand,
picking an object with something on top of it, placing on an object that
carries nothing, placing into a closed drawer. The secondary label points at
the earlier step that made the precondition false.

Example:

    1: pick a
    2: place a top b
    3: pick b          // `b` is not clear: step 2 put `a` on it";

    SpatialConflict = "E0401", Error, "spatial facts cannot all hold",
"The placements of the plan cannot all land on free space in any
configuration of the scene: two steps place objects on the same spot (the
second would land on the first), or a relation contradicts the positions it
implies. The labels are the clashing facts (an unsat core).

Example:

    2: place a front c
    4: place b front c   // the spot in front of `c` is taken by `a`";

    Overlap = "E0402", Error, "objects overlap in the scene",
"Two objects of the scene occupy the same space at the start: their boxes
(centre `at`, extents `size`) intersect. Move one of them.";

    OutsideWorkspace = "E0403", Error, "outside the workspace",
"An object of the scene, a point the code moves to, or a point of a feature
that `follow` takes the camera over (0.2 m above the table) lies outside the
scene's `workspace`.";

    OutOfReach = "E0404", Error, "out of the arm's reach",
"An object the plan uses, or a point of a feature, lies farther from the
arm's shoulder than the arm reaches with the tool pointing straight down, so
the gripper cannot grasp it or `follow` cannot take the camera over it. The shoulder stands 0.1625 m above the base at (0.15, 0, 0);
the reach (0.85 m) is counted from there to the camera 0.2 m above the
table. A point within 0.15 m of the base's vertical axis is out of reach
too: the arm cannot fold back over its own base.

Example:

    feature cord { path: [(0.4, 0, 0), (1.2, 0, 0)] }   // 1.05 m away

Fix: move the feature closer to the robot.";

    NotOnTable = "E0405", Error, "object not on the table",
"An object of the scene does not start on the table: its `at` puts it below
the table top (z < 0) or floating above it. Objects start on the table, and
`at` is the centre of the object's box: z is half its height (0.03 for a
6 cm cube). A z of 0 is accepted too: LongVIL's task files give the base of
the model there (its loader puts boxes and the drawer at z = 0).

Example:

    a: cube { at: (0.4, 0, 5) }   // five metres above the table";

    OccupiedTarget = "W0401", Warning, "placement lands on another object",
"In the file's own scene, the spot a placement releases the object over is
already occupied, so the object lands on top of what is there (auto-stacking,
as LongVIL's evaluator defines `place()`). That is the defined behaviour, but
rarely what a plan that says `left`, `front` or the like meant.";

    WrongObject = "E0501", Error, "the code grasps another object than the plan",
"The code of a `pick` step moves the gripper somewhere else than the object
the plan picks: to the wrong object, to a placement target, or not at all (a
missing `moveto`), so `pick()` closes on another object. The help gives a
configuration of the scene in which it happens. Likewise the code of a
`follow` step that follows another feature than the plan's.";

    WrongPlacement = "E0502", Error, "the code does not place the object where the plan does",
"After the code of a `place` step the object is not where the plan's own step
puts it (the relation's target, landing on the highest surface there), within
0.01 m in x and in y: the code used another direction, another reference
object, or no `moveto` before `place()`, so `place()` released the object
somewhere else. This holds even when the relation happens to hold there (a
placement measured from another object that still lies in the relation's
cone): the final state differs from the plan's, which is what final-state
accuracy compares. The label gives where the object ends up and the help
where the plan puts it, with the distance and a configuration in which it
happens.";

    WrongPrimitives = "E0503", Error, "the code's primitives do not match the plan step",
"A plan step's code calls the wrong action primitives: a `pick` step without
`pick()`, a `place` step without `place()`, a `follow` step without
`follow(feature)`, or a primitive the step does not call for (a `place()` in a `pick` step, two `pick()`s).";

    PrimitiveFails = "E0504", Error, "a primitive fails",
"A primitive of the code cannot run: `pick()` with nothing under the
end-effector or with a full hand, `place()` with an empty hand, a release
onto an object that carries nothing or into a closed container, `open()`
with nothing openable there.";

    MissingEffect = "E0505", Error, "the code does not have the action's declared effect",
"The plan step's action is declared in the file or a world (`action
turn_on(o) { effect: is_on(o) }`), and after the step's code the state is not
the one the action's `effect:` gives: a fact is left false that the effect
makes true (or the other way round), an object is not where the effect puts
it, or the code changes what the effect does not mention (the frame). The code
reaches the effect through primitives that declare theirs (`primitive
switch_on(o: object) { effect: is_on(o) }`). The message names the first fact
that differs, with a configuration in which it does.

Example:

    action turn_on(o: object) { effect: is_on(o) }
    primitive press(o: object)                      // declares no effect
    plan { 1: turn_on tap }
    code { step 1 { press(tap) } }                  // is_on(tap) stays false";

    Fragile = "W0501", Warning, "the code is right only in this scene",
"The code does what the plan says in the file's own scene, but not in another
configuration the plan allows: it relies on where the objects happen to be
(for example it grasps at the position of one object to pick another that
stands at the same spot). The help gives a configuration in which it fails.";

    FragilePrecondition = "W0502", Warning, "a precondition holds only in this scene",
"A precondition of a plan step holds in the file's own scene, but not in
another configuration the plan allows: the plan works where the objects
stand now and would fail if they stood elsewhere. An error (E0301) means the
precondition fails in this scene; this warning gives the configuration in
which it fails elsewhere, so that a program reused in another scene is
checked again.

Example:

    relation near(a, b) { … requires: x(b) <= 0.6 }   // b is at x = 0.5 here
    2: place a near b                                   // fails when b is at 0.7";

    SolverUnknown = "U0001", Error, "not verified",
"The verifier could not decide a property: z3 returned `unknown` (a timeout,
or a model that failed its re-check), the file's verification budget ran
out, or the step uses an action whose declared effect is outside what the
verifier models. grasp never reports this as verified. Raise the timeout
with `--timeout-ms`, or reproduce the query with `--dump-smt DIR` and run
`z3` on it.

Declared effects. An action's or a primitive's `effect:` is a list of

    p(x, …)  /  not p(x, …)   p a state predicate (declared without a
                              definition, `predicate is_on(o: object)`) or
                              `closed`; the arguments are parameters
    r(a, b)                   r a relation with a `target:` (or a relation
                              parameter): `a` is put at r's target from `b`,
                              landing as `place()` releases there
    condition -> effect       when `condition` holds before the step
    effect and effect         both

A predicate defined as another one (`human_is_holding(o) = holding(o)`)
stands for it. Effects read the state before the step; deletions apply
before additions; what an effect does not mention stays. A state predicate
is false at the start unless the scene names it on the object (`tap:
faucet { is_off }`). Outside the fragment: `holding` (the hand changes
only through `pick()` and `place()`), kind flags, predicates defined by a
formula, `not r(a, b)`, `or`, quantifiers, conditional placements.

A new skill, end to end:

    kind counter { size: (0.3, 0.3, 0.02), stackable }
    predicate wiped(o: object)
    action wipe(o: object) { pre: hand_empty(), not wiped(o)  effect: wiped(o) }
    primitive wipe(o: object) { pre: hand_empty()  effect: wiped(o) }
    scene { top: counter { at: (0.5, 0, 0.01) } }
    plan { 1: wipe top }
    code { step 1 { wipe(top) } }";

    Normalised = "W0101", Warning, "input normalised",
"Imported model output was read leniently, and the warning says exactly what
was assumed: typographic quotes (‘ ’ “ ”) read as straight ones, a code
fence (```python … ```, <begin_code> … <end_code>) removed, a JSON deviation
(a trailing comma, an unquoted key, a comment) tolerated. Nothing is
invented: what cannot be read unambiguously is an error.";

    ApproximateName = "W0102", Warning, "name resolved approximately",
"A name in imported model output did not match an object exactly and was
resolved to the only candidate that matches when case, spacing, hyphens and
articles are ignored, or by a unique prefix or suffix (\"box\" for \"blue box\").
The warning names the choice; an ambiguous or unknown name is an error that
lists the candidates.";

    NoTask = "W0103", Warning, "prediction without its task",
"A model's prediction was checked without the task file it belongs to, so
grasp knows the objects only by the names the prediction uses, and not where
they stand: kinds come from the names, and checks that need positions (the
file's own scene) are skipped. Give the task with `--task TASK.json`.";
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_are_unique_and_grouped() {
        let mut seen = std::collections::HashSet::new();
        for c in Code::ALL {
            assert!(seen.insert(c.as_str()), "duplicate {}", c.as_str());
            let s = c.as_str();
            assert!(s.starts_with('E') || s.starts_with('W') || s.starts_with('U'));
            assert!(!c.explanation().is_empty());
            assert_eq!(Code::parse(&s.to_lowercase()), Some(*c));
        }
    }

    #[test]
    fn every_code_has_the_stage_of_its_hundreds() {
        assert_eq!(Code::Syntax.stage(), Stage::Syntax);
        assert_eq!(Code::PositionSet.stage(), Stage::Names);
        assert_eq!(Code::FragilePrecondition.stage(), Stage::PlanCode);
        assert_eq!(Code::DemoInconsistent.stage(), Stage::Demo);
        assert_eq!(Code::DemoStateMismatch.stage(), Stage::Specification);
        assert_eq!(Code::SolverUnknown.stage(), Stage::Unverified);
        // Only `U` codes are unverified: every `E` and `W` code has a stage.
        for c in Code::ALL {
            let unverified = c.as_str().starts_with('U');
            assert_eq!(c.stage() == Stage::Unverified, unverified, "{}", c.as_str());
        }
    }
}
