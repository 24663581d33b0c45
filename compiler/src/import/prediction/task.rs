//! The task a prediction is read against: its objects (names, kinds,
//! positions) and scene, from a LongVIL task file beside the prediction or
//! bundled in it.

use super::*;

// ====================================================================== task

/// What a task file contributes to a prediction's program: its `use`
/// declarations and scene (spans in the task file), and its objects.
#[derive(Debug, Clone, PartialEq)]
pub struct TaskContext {
    /// The task's `use` declarations.
    pub uses: Vec<UseDecl>,
    /// The task's first scene.
    pub scene: Scene,
    /// The scene's objects in order.
    pub objects: Vec<TaskObject>,
    /// The task's own import diagnostics, except those about its plan and
    /// code (the ground truth, which a prediction's program does not use).
    pub diagnostics: Vec<Diagnostic>,
}

/// One object of the task: its name (span in the task file) and initial
/// position when the task gives one.
#[derive(Debug, Clone, PartialEq)]
pub struct TaskObject {
    /// The object's name, with its span in the task file.
    pub name: Name,
    /// Its `at` (x, y, z), metres, when the task gives three numbers.
    pub at: Option<[f64; 3]>,
}

/// The task context of an imported task file (see
/// [`crate::import::longvil::import_longvil`]); `None` when it has no scene.
pub fn task_context(parsed: &Parsed) -> Option<TaskContext> {
    let mut uses = Vec::new();
    let mut scene: Option<&Scene> = None;
    let mut ground_truth: Vec<Span> = Vec::new();
    for item in &parsed.file.items {
        match item {
            Item::Use(u) => uses.push(u.clone()),
            Item::Scene(s) if scene.is_none() => scene = Some(s),
            Item::Plan(p) => ground_truth.push(p.span),
            Item::Code(c) => ground_truth.push(c.span),
            _ => {}
        }
    }
    let scene = scene?.clone();
    let objects = scene
        .entries
        .iter()
        .filter_map(|e| match e {
            SceneEntry::Object(o) => Some(TaskObject {
                name: o.name.clone(),
                at: o
                    .attrs
                    .iter()
                    .find_map(|a| match (&a.name.name[..], &a.value) {
                        ("at", Some(Value::Vector(ns, _))) => match ns.as_slice() {
                            [x, y, z] => Some([x.value, y.value, z.value]),
                            _ => None,
                        },
                        _ => None,
                    }),
            }),
            _ => None,
        })
        .collect();
    let diagnostics = parsed
        .diagnostics
        .iter()
        .filter(|d| !ground_truth.iter().any(|g| contains(*g, d.span)))
        .cloned()
        .collect();
    Some(TaskContext {
        uses,
        scene,
        objects,
        diagnostics,
    })
}

pub(super) fn contains(outer: Span, inner: Span) -> bool {
    outer.file == inner.file && outer.start <= inner.start && inner.end <= outer.end
}

/// Import a task file and take its context. `Err` carries the task's
/// diagnostics when it yields no scene.
pub fn load_task(file: FileId, text: &str) -> Result<TaskContext, Vec<Diagnostic>> {
    let parsed = import_longvil(file, text);
    task_context(&parsed).ok_or(parsed.diagnostics)
}

/// Import a prediction together with its task file (two files, each span in
/// its own). When the task cannot be read, its diagnostics are part of the
/// result and the prediction is imported without a task.
pub fn import_prediction_with_task(
    file: FileId,
    text: &str,
    task_file: FileId,
    task_text: &str,
) -> Parsed {
    match load_task(task_file, task_text) {
        Ok(ctx) => import_prediction(file, text, Some(&ctx)),
        Err(diags) => {
            let mut p = import_prediction(file, text, None);
            p.diagnostics.extend(diags);
            sort_diagnostics(&mut p.diagnostics);
            p
        }
    }
}
