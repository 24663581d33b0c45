//! pest errors → where the grammar stopped, with what it expected in
//! words (never grammar rule names) and what stands there: a
//! [`SyntaxFinding::Expected`], worded in `findings.rs`.

use super::Rule;
use crate::diagnostic::Diagnostic;
use crate::findings::{Found, SyntaxFinding};
use crate::source::{floor_char_boundary, FileId, Span};
use pest::error::{Error, ErrorVariant, InputLocation};
use std::collections::BTreeSet;

/// What a rule stands for, in the words of a user; `None` for rules that
/// are an implementation detail.
/// One arm per rule: a table, long because the grammar has many rules.
fn describe(rule: Rule) -> Option<&'static str> {
    Some(match rule {
        Rule::ident | Rule::expr_ident => "a name",
        Rule::name => "a name",
        Rule::string => "a quoted name",
        Rule::number | Rule::signed_number | Rule::number_lit => "a number",
        Rule::step_no => "a step number",
        Rule::use_decl
        | Rule::scene
        | Rule::plan
        | Rule::code
        | Rule::demo
        | Rule::kind_decl
        | Rule::robot_decl
        | Rule::relation_decl
        | Rule::action_decl
        | Rule::primitive_decl
        | Rule::predicate_decl
        | Rule::axiom_decl
        | Rule::one_item => "an item (`scene`, `plan`, `code`, `demo`, `use` or a declaration)",
        Rule::object_decl => "an object such as `red_block: block { at: (0.4, 0, 0.03) }`",
        Rule::feature_decl => {
            "a feature such as `feature cord { path: [(0.4, 0, 0), (0.5, 0, 0)] }`"
        }
        Rule::frame_decl => "`frame`",
        Rule::workspace_decl => "`workspace`",
        Rule::attr_block => "`{` with attributes",
        Rule::attr => "an attribute",
        Rule::value => "a value",
        Rule::vec | Rule::vec3 => "a vector such as `(0.4, 0.0, 0.03)`",
        Rule::list => "a list such as `[(0.4, 0, 0), (0.5, 0, 0)]`",
        Rule::plan_step => "a plan step such as `1: pick red_block`",
        Rule::frames => "`@frames(…)`",
        Rule::code_step => "a code step such as `step 1 { … }`",
        Rule::let_stmt | Rule::expr_stmt => "a statement",
        Rule::code_call | Rule::expr_call => "a call",
        Rule::timestep => "a timestep such as `t 1 { … }`",
        Rule::start_section => "`start:`",
        Rule::action_section => "`action:`",
        Rule::end_section => "`end:`",
        Rule::atom_list | Rule::atom => "a predicate such as `is_open(drawer)`",
        Rule::negation => "`not`",
        Rule::param_list => "a parameter list `(…)`",
        Rule::param => "a parameter",
        Rule::alias_list => "`alias`",
        Rule::clause_block => "`{`",
        Rule::clause => "a clause such as `pre: …`",
        Rule::expr
        | Rule::quant
        | Rule::iff
        | Rule::implies
        | Rule::disj
        | Rule::conj
        | Rule::negated
        | Rule::cmp
        | Rule::sum
        | Rule::product
        | Rule::unary
        | Rule::paren => "an expression",
        Rule::iff_op => "`<->`",
        Rule::implies_op => "`->`",
        Rule::cmp_op => "a comparison",
        Rule::add_op | Rule::mul_op | Rule::neg_op | Rule::minus => "an operator",
        Rule::kw_use => "`use`",
        Rule::kw_scene => "`scene`",
        Rule::kw_plan => "`plan`",
        Rule::kw_code => "`code`",
        Rule::kw_demo => "`demo`",
        Rule::kw_kind => "`kind`",
        Rule::kw_robot => "`robot`",
        Rule::kw_relation => "`relation`",
        Rule::kw_action => "`action`",
        Rule::kw_primitive => "`primitive`",
        Rule::kw_predicate => "`predicate`",
        Rule::kw_axiom => "`axiom`",
        Rule::kw_alias => "`alias`",
        Rule::kw_frame => "`frame`",
        Rule::kw_workspace => "`workspace`",
        Rule::kw_step => "`step`",
        Rule::kw_let => "`let`",
        Rule::kw_t => "`t`",
        Rule::kw_start => "`start`",
        Rule::kw_end => "`end`",
        Rule::kw_not => "`not`",
        Rule::kw_and => "`and`",
        Rule::kw_or => "`or`",
        Rule::kw_true => "`true`",
        Rule::kw_false => "`false`",
        Rule::kw_forall => "`forall`",
        Rule::kw_exists => "`exists`",
        Rule::kw_from => "`from`",
        Rule::kw_to => "`to`",
        Rule::module_path => "a module path such as `std::tabletop`",
        _ => return None,
    })
}

/// What stands at the error position, for "found …".
fn found(rest: &str, at: usize) -> Found {
    let tail = rest.get(at..).unwrap_or("");
    let Some(c) = tail.chars().next() else {
        return Found::EndOfFile;
    };
    if c == '\n' || c == '\r' {
        return Found::EndOfLine;
    }
    if c.is_alphanumeric() || c == '_' {
        let word: String = tail
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_' || *c == '.')
            .collect();
        return Found::Word(word);
    }
    match c {
        '\u{2018}' | '\u{2019}' | '\u{201c}' | '\u{201d}' => Found::TypographicQuote(c),
        _ => Found::Char(c),
    }
}

pub(super) fn syntax_error(file: FileId, base: usize, rest: &str, e: &Error<Rule>) -> Diagnostic {
    let mut at = match e.location {
        InputLocation::Pos(p) => p,
        InputLocation::Span((s, _)) => s,
    };
    let mut expected: BTreeSet<String> = BTreeSet::new();
    if let ErrorVariant::ParsingError { positives, .. } = &e.variant {
        expected.extend(
            positives
                .iter()
                .filter_map(|r| describe(*r))
                .map(str::to_string),
        );
    }
    if let Some(attempts) = e.parse_attempts() {
        if attempts.max_position >= at {
            if attempts.max_position > at {
                expected.clear();
                at = attempts.max_position;
            }
            let mut punct = BTreeSet::new();
            for t in attempts.expected_tokens() {
                // Only literal punctuation is worth naming; character
                // ranges and the first characters of names, strings,
                // comments and signs come from inside lexemes.
                let token = t.to_string();
                let literal = !token.contains("..") || token == "..";
                let lexeme_start = matches!(token.as_str(), "//" | "\"" | "_" | "-" | "^");
                if literal
                    && !lexeme_start
                    && (token.chars().all(|c| c.is_ascii_punctuation()) || token == "@frames")
                {
                    punct.insert(format!("`{token}`"));
                }
            }
            let mut phrases = BTreeSet::new();
            for stack in attempts.call_stacks() {
                if let Some(rule) = stack.deepest.get_rule() {
                    if let Some(d) = describe(*rule) {
                        phrases.insert(d.to_string());
                    }
                }
            }
            if !punct.is_empty() {
                // Punctuation is the most precise hint; keep only the
                // lexeme-level phrases beside it.
                phrases.retain(|p| {
                    matches!(
                        p.as_str(),
                        "a name" | "a quoted name" | "a number" | "a step number"
                    )
                });
            }
            expected.extend(punct);
            expected.extend(phrases);
        }
    }
    // Keep the list short and specific.
    let expected: Vec<String> = expected.into_iter().take(6).collect();
    let at = floor_char_boundary(rest, at);
    let len = rest
        .get(at..)
        .and_then(|t| t.chars().next())
        .filter(|c| *c != '\n')
        .map_or(0, char::len_utf8);
    SyntaxFinding::Expected {
        span: Span::new(file, base + at, base + at + len),
        expected,
        found: found(rest, at),
    }
    .diagnostic()
}
