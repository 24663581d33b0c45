//! The JSON Schema (`grasp schema KIND`) of a structured output a
//! vision-language model should be asked for, so that what it writes is
//! something grasp imports.
//!
//! The schemas are draft 2020-12 and use only the keywords OpenAI and vLLM
//! structured output accept (`type`, `properties`, `required`, `items`,
//! `enum`, `pattern`, `minItems`, `description`, `additionalProperties`):
//! no `$ref`, no `oneOf`. Every object closes itself with
//! `"additionalProperties": false`, except the `positions` map, whose
//! values are described by an `additionalProperties` schema.

use serde_json::{json, Value};

/// Which structured output.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SchemaKind {
    /// A LongVIL action plan: `{"action_sequences": [...]}`.
    Plan,
    /// LongVIL robot code, one string per plan step: `{"code": [...]}`.
    Code,
    /// A whole LongVIL task file (objects, positions, plan and code).
    Task,
    /// A Video2Demo state–action sequence: `{"timesteps": [...]}`.
    Demo,
}

const SCHEMA_DRAFT: &str = "https://json-schema.org/draft/2020-12/schema";

/// One LongVIL plan action.
/// (One anchored group rather than `^…$|^…$`: grammar-constrained decoders
/// handle anchors only at the ends.)
pub const ACTION_PATTERN: &str =
    r"^((pick|open|close)\('[^']+'\)|place\('[^']+', ?'(left|right|front|behind|top|into)'\))$";

/// One line of LongVIL robot code (without anchors).
const CODE_LINE: &str = r"([A-Za-z_][A-Za-z0-9_]* ?= ?getpos\('[^']+'(, ?'(left|right|front|behind|top|into)')?\)|moveto\([A-Za-z_][A-Za-z0-9_]*\)|(pick|place|open|close)\(\))";

/// A Video2Demo state or action: a call with quoted arguments.
pub const PREDICATE_PATTERN: &str = r"^[a-z_][a-z0-9_]*\(('[^']*'(, ?'[^']*')*)?\)$";

/// One line of code, anchored.
fn code_line_pattern() -> String {
    format!("^{CODE_LINE}$")
}

/// The code of one plan step: lines separated by `\n` (a final newline is
/// allowed).
fn code_step_pattern() -> String {
    format!("^{CODE_LINE}(\\n{CODE_LINE})*\\n?$")
}

const ACTION_DESCRIPTION: &str =
    "One plan action, a Python-style call with single-quoted arguments: \
    `pick('object')` grasps an object; `place('reference', 'direction')` places the object picked \
    last relative to the reference object, with direction one of left, right, front, behind, top \
    (on top of the reference) or into (inside a container); `open('object')` and \
    `close('object')` open or close an openable object (a drawer, a box) while the hand is empty.";

/// What a step's code may be, in words: in the schemas' descriptions and in
/// the system prompt.
pub const CODE_DESCRIPTION: &str = "Robot primitive code, one line per statement, of the forms \
    `name = getpos('object')` (the grasp point of an object), \
    `name = getpos('object', 'direction')` (the target of placing next to, on top of or into the \
    object; direction one of left, right, front, behind, top, into), `moveto(name)` (move the \
    end-effector to a position computed before), `pick()` (close the gripper on the object under \
    the end-effector), `place()` (release the held object), `open()` and `close()` (open or close \
    the openable object at the end-effector). Names are Python identifiers.";

fn action_sequences() -> Value {
    json!({
        "type": "array",
        "description": "The plan: one action per step, in order. Every place follows the pick of \
                        the object it places.",
        "minItems": 1,
        "items": {
            "type": "string",
            "description": ACTION_DESCRIPTION,
            "pattern": ACTION_PATTERN
        }
    })
}

fn plan() -> Value {
    json!({
        "$schema": SCHEMA_DRAFT,
        "title": "LongVIL action plan",
        "description": "The action plan of a tabletop manipulation task seen in a demonstration \
                        video, as LongVIL writes it.",
        "type": "object",
        "properties": { "action_sequences": action_sequences() },
        "required": ["action_sequences"],
        "additionalProperties": false
    })
}

fn code() -> Value {
    json!({
        "$schema": SCHEMA_DRAFT,
        "title": "LongVIL robot code",
        "description": "The robot code that carries out a plan: one string per plan step, in the \
                        order of the plan.",
        "type": "object",
        "properties": {
            "code": {
                "type": "array",
                "description": "One entry per plan step.",
                "minItems": 1,
                "items": {
                    "type": "string",
                    "description": format!(
                        "The code of one plan step: newline-separated lines ending with the one \
                         action primitive of the step (pick(), place(), open() or close()). \
                         {CODE_DESCRIPTION}"
                    ),
                    "pattern": code_step_pattern()
                }
            }
        },
        "required": ["code"],
        "additionalProperties": false
    })
}

fn task() -> Value {
    let number = |axis: &str| json!({ "type": "number", "description": format!("The {axis} coordinate, in metres.") });
    json!({
        "$schema": SCHEMA_DRAFT,
        "title": "LongVIL task",
        "description": "A LongVIL tabletop task: the objects on the table, where they are, the \
                        action plan and the robot code that carries it out.",
        "type": "object",
        "properties": {
            "id": { "type": "string", "description": "The task's name." },
            "object_list": {
                "type": "array",
                "description": "The objects on the table, named `color kind` (for example \
                                `green cuboid`); every name used in the plan and the code is one \
                                of these.",
                "minItems": 1,
                "items": { "type": "string" }
            },
            "positions": {
                "type": "object",
                "description": "Where each object of `object_list` is: its name → {x, y, z}, in \
                                metres in the robot's frame.",
                "additionalProperties": {
                    "type": "object",
                    "properties": { "x": number("x"), "y": number("y"), "z": number("z") },
                    "required": ["x", "y", "z"],
                    "additionalProperties": false
                }
            },
            "action_sequences": action_sequences(),
            "code": {
                "type": "array",
                "description": format!(
                    "The robot code, one line per entry; a plan step's code ends with its action \
                     primitive. {CODE_DESCRIPTION}"
                ),
                "items": { "type": "string", "pattern": code_line_pattern() }
            },
            "level": { "type": "string", "description": "The task's difficulty level, e.g. \"2\"." },
            "task_horizon": {
                "type": "integer",
                "description": "The number of pick-and-place moves (a pick and its place count as one)."
            }
        },
        "required": ["id", "object_list", "positions", "action_sequences", "code"],
        "additionalProperties": false
    })
}

fn demo() -> Value {
    let states = |which: &str| {
        json!({
            "type": "array",
            "description": format!(
                "The facts that hold {which}, as predicate calls such as \
                 `human_is_holding('spoon')`, `is_on_top_of('cup', 'plate')`, \
                 `is_inside('spoon', 'drawer')`, `is_open('drawer')` or `hand_is_empty()`."
            ),
            "items": { "type": "string", "pattern": PREDICATE_PATTERN }
        })
    };
    json!({
        "$schema": SCHEMA_DRAFT,
        "title": "Video2Demo state–action sequence",
        "description": "What a human does in a demonstration video, timestep by timestep: the \
                        states before, the one action, the states after.",
        "type": "object",
        "properties": {
            "timesteps": {
                "type": "array",
                "description": "The timesteps in order, numbered 1, 2, 3, …; the start states of \
                                a timestep are the end states of the one before.",
                "minItems": 1,
                "items": {
                    "type": "object",
                    "properties": {
                        "timestep": { "type": "integer", "description": "1 for the first timestep, then 2, 3, …" },
                        "start_states": states("before the action"),
                        "action": {
                            "type": "string",
                            "description": "The action, a call such as `pick_up('mug')`, \
                                            `place_down_at('mug', 'countertop')`, \
                                            `open('drawer')`, `close('drawer')`, \
                                            `turn_on('faucet')`.",
                            "pattern": PREDICATE_PATTERN
                        },
                        "end_states": states("after the action")
                    },
                    "required": ["timestep", "start_states", "action", "end_states"],
                    "additionalProperties": false
                }
            }
        },
        "required": ["timesteps"],
        "additionalProperties": false
    })
}

/// The JSON Schema of `kind`.
pub fn schema(kind: SchemaKind) -> Value {
    match kind {
        SchemaKind::Plan => plan(),
        SchemaKind::Code => code(),
        SchemaKind::Task => task(),
        SchemaKind::Demo => demo(),
    }
}
