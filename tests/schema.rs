//! `grasp schema KIND`: the schemas are valid JSON Schema of the intended
//! shape, use only the keywords structured-output engines accept, and
//! documents that satisfy them are imported by `grasp check` without errors.
#![cfg(test)]

mod common;
use common::grasp;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

const KINDS: &[&str] = &["plan", "code", "task", "demo"];
/// LongVIL's example task, from the shared corpus beside the checkout
/// (skipped when absent).
const EXAMPLE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../shared/corpus/longvil/data/example/example/example.json"
);

fn schema_of(kind: &str) -> Value {
    let out = grasp(&["schema", kind]);
    assert!(out.status.success(), "grasp schema {kind}: {:?}", out);
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("schema {kind} is not JSON: {e}"))
}

/// A fresh directory for one test's files.
fn temp_dir(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("grasp-schema-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn write(dir: &Path, name: &str, value: &Value) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, serde_json::to_string_pretty(value).unwrap()).unwrap();
    path
}

/// `grasp check --no-verify [extra…] FILE` exits 0 and prints no error.
fn assert_imports(path: &Path, extra: &[&str]) {
    let mut args = vec!["check", "--no-verify"];
    args.extend_from_slice(extra);
    let file = path.to_str().unwrap();
    args.push(file);
    let out = grasp(&args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "grasp {args:?} failed:\n{stdout}\n{stderr}"
    );
    for line in stderr.lines().chain(stdout.lines()) {
        let t = line.trim_start();
        let is_code = t.len() == 5
            && t.starts_with('E')
            && t.get(1..)
                .is_some_and(|d| d.chars().all(|c| c.is_ascii_digit()));
        assert!(
            !is_code && !t.starts_with('×') && !t.starts_with("error"),
            "error line from grasp {args:?}: {line}\n{stderr}"
        );
    }
    assert!(stdout.contains(": ok"), "grasp {args:?}: {stdout}");
}

// ------------------------------------------------------------ a tiny validator

/// Check `value` against `schema` for the keywords the schemas use
/// (`pattern` is not checked here: there is no regex engine; the pattern
/// strings are compared with the intended ones in `patterns_are_the_intended_ones`).
fn validate(schema: &Value, value: &Value, at: &str, errors: &mut Vec<String>) {
    if let Some(t) = schema.get("type").and_then(Value::as_str) {
        let ok = match t {
            "object" => value.is_object(),
            "array" => value.is_array(),
            "string" => value.is_string(),
            "integer" => value.is_i64() || value.is_u64(),
            "number" => value.is_number(),
            "boolean" => value.is_boolean(),
            other => panic!("unexpected type {other} at {at}"),
        };
        if !ok {
            errors.push(format!("{at}: expected {t}, found {value}"));
            return;
        }
    }
    if let Some(options) = schema.get("enum").and_then(Value::as_array) {
        if !options.contains(value) {
            errors.push(format!("{at}: {value} is not one of {options:?}"));
        }
    }
    if let Some(items) = value.as_array() {
        if let Some(min) = schema.get("minItems").and_then(Value::as_u64) {
            if (items.len() as u64) < min {
                errors.push(format!("{at}: fewer than {min} items"));
            }
        }
        if let Some(item) = schema.get("items") {
            for (i, v) in items.iter().enumerate() {
                validate(item, v, &format!("{at}[{i}]"), errors);
            }
        }
    }
    if let Some(object) = value.as_object() {
        let props = schema.get("properties").and_then(Value::as_object);
        for r in schema
            .get("required")
            .and_then(Value::as_array)
            .into_iter()
            .flatten()
        {
            let r = r.as_str().unwrap();
            if !object.contains_key(r) {
                errors.push(format!("{at}: missing required `{r}`"));
            }
        }
        for (k, v) in object {
            match props.and_then(|p| p.get(k)) {
                Some(s) => validate(s, v, &format!("{at}.{k}"), errors),
                None => match schema.get("additionalProperties") {
                    Some(Value::Bool(false)) => {
                        errors.push(format!("{at}: unexpected property `{k}`"))
                    }
                    Some(s @ Value::Object(_)) => validate(s, v, &format!("{at}.{k}"), errors),
                    _ => {}
                },
            }
        }
    }
}

fn assert_valid(schema: &Value, doc: &Value) {
    let mut errors = Vec::new();
    validate(schema, doc, "$", &mut errors);
    assert!(errors.is_empty(), "{errors:#?}\nin {doc:#}");
}

fn assert_invalid(schema: &Value, doc: &Value) {
    let mut errors = Vec::new();
    validate(schema, doc, "$", &mut errors);
    assert!(!errors.is_empty(), "accepted: {doc:#}");
}

// ------------------------------------------------------------ sample documents

/// The example task, or `None` (with a message) when the corpus is absent.
fn example() -> Option<Value> {
    match std::fs::read_to_string(EXAMPLE) {
        Ok(text) => Some(serde_json::from_str(&text).unwrap()),
        Err(_) => {
            eprintln!("skipping the LongVIL example part: {EXAMPLE} is absent");
            None
        }
    }
}

/// A task file of the schema's fields only.
fn task_doc(id: &str, objects: &Value, positions: &Value, plan: &Value, code: &Value) -> Value {
    json!({
        "id": id,
        "object_list": objects,
        "positions": positions,
        "action_sequences": plan,
        "code": code,
    })
}

fn drawer_task() -> Value {
    json!({
        "id": "level1_drawer_1",
        "object_list": ["wooden drawer", "green cube"],
        "level": "1",
        "positions": {
            "wooden drawer": {"x": 0.6, "y": 0.0, "z": 0.06},
            "green cube": {"x": 0.35, "y": 0.15, "z": 0.03}
        },
        "action_sequences": [
            "open('wooden drawer')",
            "pick('green cube')",
            "place('wooden drawer', 'into')",
            "close('wooden drawer')"
        ],
        "code": [
            "drawer_pos = getpos('wooden drawer')",
            "moveto(drawer_pos)",
            "open()",
            "cube_pos = getpos('green cube')",
            "moveto(cube_pos)",
            "pick()",
            "drawer_into = getpos('wooden drawer', 'into')",
            "moveto(drawer_into)",
            "place()",
            "moveto(drawer_pos)",
            "close()"
        ],
        "task_horizon": 3
    })
}

fn tower_task() -> Value {
    json!({
        "id": "level1_tower_2",
        "object_list": ["red cube", "blue cube", "yellow cylinder"],
        "positions": {
            "red cube": {"x": 0.3, "y": 0.2, "z": 0.03},
            "blue cube": {"x": 0.45, "y": -0.1, "z": 0.03},
            "yellow cylinder": {"x": 0.4, "y": 0.25, "z": 0.03}
        },
        "action_sequences": [
            "pick('red cube')",
            "place('blue cube','top')",
            "pick('yellow cylinder')",
            "place('blue cube', 'left')"
        ],
        "code": [
            "red_cube_pos=getpos('red cube')",
            "moveto(red_cube_pos)",
            "pick()",
            "blue_cube_top=getpos('blue cube','top')",
            "moveto(blue_cube_top)",
            "place()",
            "yellow_cylinder_pos=getpos('yellow cylinder')",
            "moveto(yellow_cylinder_pos)",
            "pick()",
            "blue_cube_left=getpos('blue cube', 'left')",
            "moveto(blue_cube_left)",
            "place()"
        ]
    })
}

/// The plan and code of the example task as a model would answer the plan
/// and code schemas.
fn example_plan_and_code(example: &Value) -> (Value, Value) {
    let plan = json!({ "action_sequences": example["action_sequences"] });
    let code = json!({ "code": [
        "green_cuboid_pos = getpos('green cuboid')\nmoveto(green_cuboid_pos)\npick()",
        "blue_hexagonalprism_front = getpos('blue hexagonalprism', 'front')\nmoveto(blue_hexagonalprism_front)\nplace()",
        "purple_triangularprism_pos=getpos('purple triangularprism')\nmoveto(purple_triangularprism_pos)\npick()",
        "blue_hexagonalprism_left=getpos('blue hexagonalprism','left')\nmoveto(blue_hexagonalprism_left)\nplace()\n",
        "red_cylinder_pos = getpos('red cylinder')\nmoveto(red_cylinder_pos)\npick()",
        "blue_hexagonalprism_top = getpos('blue hexagonalprism', 'top')\nmoveto(blue_hexagonalprism_top)\nplace()"
    ]});
    (plan, code)
}

/// A plan answer and a code answer combined into a task file.
fn combine(id: &str, objects: &Value, positions: &Value, plan: &Value, code: &Value) -> Value {
    let steps = code["code"].as_array().unwrap();
    assert_eq!(
        steps.len(),
        plan["action_sequences"].as_array().unwrap().len()
    );
    let lines: Vec<Value> = steps
        .iter()
        .flat_map(|s| {
            s.as_str()
                .unwrap()
                .lines()
                .map(|l| json!(l))
                .collect::<Vec<_>>()
        })
        .collect();
    task_doc(
        id,
        objects,
        positions,
        &plan["action_sequences"],
        &json!(lines),
    )
}

fn drawer_demo() -> Value {
    json!({ "timesteps": [
        {
            "timestep": 1,
            "start_states": ["hand_is_empty()", "is_closed('drawer')", "is_on_top_of('spoon', 'table')"],
            "action": "open('drawer')",
            "end_states": ["hand_is_empty()", "is_open('drawer')", "is_on_top_of('spoon', 'table')"]
        },
        {
            "timestep": 2,
            "start_states": ["hand_is_empty()", "is_open('drawer')", "is_on_top_of('spoon', 'table')"],
            "action": "pick_up('spoon')",
            "end_states": ["human_is_holding('spoon')", "is_open('drawer')"]
        },
        {
            "timestep": 3,
            "start_states": ["human_is_holding('spoon')", "is_open('drawer')"],
            "action": "place_down_at('spoon', 'drawer')",
            "end_states": ["hand_is_empty()", "is_open('drawer')", "is_inside('spoon','drawer')"]
        },
        {
            "timestep": 4,
            "start_states": ["hand_is_empty()", "is_open('drawer')", "is_inside('spoon','drawer')"],
            "action": "close('drawer')",
            "end_states": ["hand_is_empty()", "is_closed('drawer')", "is_inside('spoon','drawer')"]
        }
    ]})
}

fn kitchen_demo() -> Value {
    json!({ "timesteps": [
        {
            "timestep": 1,
            "start_states": ["hand_is_empty()", "is_off('faucet')", "is_empty('mug')"],
            "action": "pick_up('mug')",
            "end_states": ["human_is_holding('mug')", "is_off('faucet')", "is_empty('mug')"]
        },
        {
            "timestep": 2,
            "start_states": ["human_is_holding('mug')", "is_off('faucet')", "is_empty('mug')"],
            "action": "place_down_at('mug', 'sink')",
            "end_states": ["hand_is_empty()", "is_on_top_of('mug', 'sink')", "is_off('faucet')"]
        },
        {
            "timestep": 3,
            "start_states": ["hand_is_empty()", "is_on_top_of('mug', 'sink')", "is_off('faucet')"],
            "action": "turn_on('faucet')",
            "end_states": ["is_on('faucet')", "is_filled_with('mug', 'water')"]
        }
    ]})
}

// ------------------------------------------------------------ tests

#[test]
fn every_kind_prints_a_json_schema() {
    for kind in KINDS {
        let s = schema_of(kind);
        assert_eq!(
            s["$schema"], "https://json-schema.org/draft/2020-12/schema",
            "{kind}"
        );
        assert_eq!(s["type"], "object", "{kind}");
        assert!(
            s["title"].is_string() && s["description"].is_string(),
            "{kind}"
        );
        assert!(s["required"].is_array(), "{kind}");
    }
    assert!(!grasp(&["schema", "nonsense"]).status.success());
}

/// Only keywords OpenAI / vLLM structured output accept; every object is
/// closed or maps to a closed schema; `required` names declared properties.
#[test]
fn schemas_use_only_portable_keywords() {
    const ALLOWED: &[&str] = &[
        "type",
        "properties",
        "required",
        "items",
        "enum",
        "pattern",
        "minItems",
        "description",
        "additionalProperties",
    ];
    fn walk(s: &Value, at: &str, root: bool) {
        let obj = s
            .as_object()
            .unwrap_or_else(|| panic!("{at}: not a schema object"));
        for k in obj.keys() {
            let top = root && (k == "$schema" || k == "title");
            assert!(top || ALLOWED.contains(&k.as_str()), "{at}: keyword `{k}`");
        }
        if s["type"] == "object" {
            let additional = &s["additionalProperties"];
            assert!(
                additional == &json!(false) || additional.is_object(),
                "{at}: open object"
            );
            if let Some(props) = s["properties"].as_object() {
                for r in s["required"].as_array().unwrap() {
                    assert!(
                        props.contains_key(r.as_str().unwrap()),
                        "{at}: required {r}"
                    );
                }
                for (k, p) in props {
                    walk(p, &format!("{at}.{k}"), false);
                }
            }
            if additional.is_object() {
                walk(additional, &format!("{at}.*"), false);
            }
        }
        if let Some(items) = s.get("items") {
            walk(items, &format!("{at}[]"), false);
        }
    }
    for kind in KINDS {
        walk(&schema_of(kind), kind, true);
    }
}

#[test]
fn schemas_have_the_intended_shape() {
    let plan = schema_of("plan");
    assert_eq!(plan["required"], json!(["action_sequences"]));
    assert_eq!(
        plan["properties"]["action_sequences"]["items"]["type"],
        "string"
    );
    let place = plan["properties"]["action_sequences"]["items"]["description"]
        .as_str()
        .unwrap();
    assert!(place.contains("place('reference', 'direction')") && place.contains("picked"));

    let code = schema_of("code");
    assert_eq!(code["required"], json!(["code"]));
    let d = code["properties"]["code"]["items"]["description"]
        .as_str()
        .unwrap();
    for form in [
        "getpos('object')",
        "getpos('object', 'direction')",
        "moveto(name)",
        "pick()",
        "place()",
        "open()",
        "close()",
    ] {
        assert!(d.contains(form), "code description lacks {form}");
    }

    let task = schema_of("task");
    assert_eq!(
        task["required"],
        json!(["id", "object_list", "positions", "action_sequences", "code"])
    );
    assert_eq!(task["properties"]["object_list"]["minItems"], 1);
    let pos = &task["properties"]["positions"]["additionalProperties"];
    assert_eq!(pos["required"], json!(["x", "y", "z"]));
    assert_eq!(pos["properties"]["x"]["type"], "number");
    assert_eq!(
        task["properties"]["action_sequences"],
        plan["properties"]["action_sequences"]
    );
    assert!(
        task["properties"]["level"].is_object() && task["properties"]["task_horizon"].is_object()
    );

    let demo = schema_of("demo");
    assert_eq!(demo["required"], json!(["timesteps"]));
    let step = &demo["properties"]["timesteps"]["items"];
    assert_eq!(
        step["required"],
        json!(["timestep", "start_states", "action", "end_states"])
    );
    assert_eq!(step["properties"]["timestep"]["type"], "integer");
}

#[test]
fn patterns_are_the_intended_ones() {
    const DIRS: &str = "(left|right|front|behind|top|into)";
    let action = format!(r"^((pick|open|close)\('[^']+'\)|place\('[^']+', ?'{DIRS}'\))$");
    let line = format!(
        r"([A-Za-z_][A-Za-z0-9_]* ?= ?getpos\('[^']+'(, ?'{DIRS}')?\)|moveto\([A-Za-z_][A-Za-z0-9_]*\)|(pick|place|open|close)\(\))"
    );
    let predicate = r"^[a-z_][a-z0-9_]*\(('[^']*'(, ?'[^']*')*)?\)$";

    let plan = schema_of("plan");
    assert_eq!(
        plan["properties"]["action_sequences"]["items"]["pattern"],
        action.as_str()
    );
    let task = schema_of("task");
    assert_eq!(
        task["properties"]["action_sequences"]["items"]["pattern"],
        action.as_str()
    );
    assert_eq!(
        task["properties"]["code"]["items"]["pattern"],
        format!("^{line}$")
    );
    let code = schema_of("code");
    assert_eq!(
        code["properties"]["code"]["items"]["pattern"],
        format!(r"^{line}(\n{line})*\n?$")
    );
    let demo = schema_of("demo");
    let step = &demo["properties"]["timesteps"]["items"]["properties"];
    assert_eq!(step["action"]["pattern"], predicate);
    assert_eq!(step["start_states"]["items"]["pattern"], predicate);
    assert_eq!(step["end_states"]["items"]["pattern"], predicate);
}

#[test]
fn the_validator_rejects_what_it_should() {
    let task = schema_of("task");
    let mut t = tower_task();
    assert_valid(&task, &t);
    t["class"] = json!("blockmanipulation");
    assert_invalid(&task, &t);
    let mut t = tower_task();
    t.as_object_mut().unwrap().remove("positions");
    assert_invalid(&task, &t);
    let mut t = tower_task();
    t["positions"]["red cube"] = json!({"x": 0.3, "y": 0.2});
    assert_invalid(&task, &t);
    let mut t = tower_task();
    t["object_list"] = json!([]);
    assert_invalid(&task, &t);
    let demo = schema_of("demo");
    let mut d = kitchen_demo();
    d["timesteps"][0]["timestep"] = json!("1");
    assert_invalid(&demo, &d);
}

#[test]
fn task_documents_import() {
    let schema = schema_of("task");
    let dir = temp_dir("task");
    let mut docs = vec![("drawer", drawer_task()), ("tower", tower_task())];
    if let Some(e) = example() {
        docs.push((
            "example",
            task_doc(
                e["id"].as_str().unwrap(),
                &e["object_list"],
                &e["positions"],
                &e["action_sequences"],
                &e["code"],
            ),
        ));
    }
    for (name, doc) in docs {
        assert_valid(&schema, &doc);
        assert_imports(&write(&dir, &format!("{name}.json"), &doc), &[]);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn plan_and_code_documents_combine_into_tasks_that_import() {
    let (plan_schema, code_schema) = (schema_of("plan"), schema_of("code"));
    let dir = temp_dir("plan-code");
    let drawer = drawer_task();
    let drawer_plan = json!({ "action_sequences": drawer["action_sequences"] });
    let drawer_code = json!({ "code": [
        "drawer_pos = getpos('wooden drawer')\nmoveto(drawer_pos)\nopen()",
        "cube_pos = getpos('green cube')\nmoveto(cube_pos)\npick()",
        "drawer_into = getpos('wooden drawer', 'into')\nmoveto(drawer_into)\nplace()",
        "drawer_pos = getpos('wooden drawer')\nmoveto(drawer_pos)\nclose()"
    ]});
    let mut cases = vec![(
        "drawer",
        drawer["object_list"].clone(),
        drawer["positions"].clone(),
        drawer_plan,
        drawer_code,
    )];
    if let Some(e) = example() {
        let (plan, code) = example_plan_and_code(&e);
        cases.push((
            "example",
            e["object_list"].clone(),
            e["positions"].clone(),
            plan,
            code,
        ));
    }
    for (name, objects, positions, plan, code) in cases {
        assert_valid(&plan_schema, &plan);
        assert_valid(&code_schema, &code);
        let task = combine(name, &objects, &positions, &plan, &code);
        assert_valid(&schema_of("task"), &task);
        assert_imports(&write(&dir, &format!("{name}.json"), &task), &[]);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn demo_documents_import() {
    let schema = schema_of("demo");
    let dir = temp_dir("demo");
    for (name, doc) in [("drawer", drawer_demo()), ("kitchen", kitchen_demo())] {
        assert_valid(&schema, &doc);
        assert_imports(
            &write(&dir, &format!("{name}.json"), &doc),
            &["--from", "video2demo"],
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
