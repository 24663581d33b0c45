//! The generator of a LongVILBench-shaped suite: tasks in the real task-JSON
//! schema (`id`, `object_list`, `level`, `action_sequences`, `class`,
//! `positions`, `code`, `task_horizon`), three categories, three levels.
//!
//! Tasks are feasible by construction: the scene is compiled once and every
//! action the generator considers is run by the symbolic executor
//! ([`exec::apply`], the reference semantics of `getpos`, `pick`, `place`
//! and `open`) from the world so far, at the positions the task file
//! writes — where an object lands, on what, and whether the executor can
//! do it at all are the executor's; the generator keeps no model of its
//! own. Its own rules only keep tasks plausible: a planar target free and
//! in the table's region, towers of at most three, a container's pile below
//! its rim. Every task is then checked by the verifier; one it flags is
//! drawn again from the same stream, so the suite stays a function of the
//! seed.
//! Object geometry (sizes, interiors, flags, the poses the world fixes) is
//! read from `std::longvil`, never repeated here.
//!
//! Scenes are drawn as LongVIL's simulator draws them: every object's
//! origin uniform in x ∈ [-0.2, 0.2], y ∈ [-0.7, -0.3] at z = 0.03 (with a
//! drawer, which always stands at (0.5, -0.35, 0): x ∈ [-0.2, 0.05] or
//! x ∈ [0.1, 0.2] × y ∈ [-0.7, -0.55]), redrawn until every pair is more
//! than 0.15 m apart — and, grasp's own rule, 4 cm clear of a container's
//! walls, where the gripper's fingers go.

use crate::rng::Rng;
use grasp_compiler::ir::{ObjectId, Op, Program, Reg};
use grasp_compiler::source::{FileId, Span};
use grasp_compiler::{InputFormat, Session};
use grasp_runtime::exec::{self, Event, Support};
use grasp_verify::{Compile, CompileOptions};
use serde::Serialize;
use std::collections::BTreeMap;

/// A LongVILBench task category.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Category {
    /// Block manipulation (`blockmanipulation`): blocks only, no container.
    Blocks,
    /// Tabletop cleanup (`tabletopcleanup`): blocks and a box, and in half the
    /// scenes a drawer.
    Cleanup,
    /// Vegetable sorting (`vegetablesorting`): vegetables and a box.
    Vegetables,
}

impl Category {
    /// The categories in the order the suite takes them in turn.
    pub const ALL: [Category; 3] = [Category::Blocks, Category::Cleanup, Category::Vegetables];

    /// The `class` field, as LongVILBench spells it.
    pub fn class(self) -> &'static str {
        match self {
            Category::Blocks => "blockmanipulation",
            Category::Cleanup => "tabletopcleanup",
            Category::Vegetables => "vegetablesorting",
        }
    }
}

const BLOCK_KINDS: &[&str] = &[
    "cube",
    "cuboid",
    "cylinder",
    "hexagonalprism",
    "triangularprism",
];
const PRODUCE_KINDS: &[&str] = &[
    "banana", "carrot", "chili", "corn", "eggplant", "potato", "tomato",
];
/// Every kind a suite uses: five blocks, seven vegetables, a box and a drawer.
pub const KINDS: [&str; 14] = [
    "cube",
    "cuboid",
    "cylinder",
    "hexagonalprism",
    "triangularprism",
    "banana",
    "carrot",
    "chili",
    "corn",
    "eggplant",
    "potato",
    "tomato",
    "box",
    "drawer",
];
const BLOCK_COLORS: &[&str] = &[
    "red", "green", "blue", "yellow", "purple", "orange", "pink", "white",
];
const PRODUCE_COLORS: &[&str] = &["yellow", "orange", "red", "green", "purple", "brown"];

/// Where LongVIL's simulator spawns objects (x, y of the model origin).
const SPAWN: ([f64; 2], [f64; 2]) = ([-0.2, -0.7], [0.2, -0.3]);
/// Where it spawns them when the scene has a drawer: two regions clear of it.
const SPAWN_WITH_DRAWER: [([f64; 2], [f64; 2]); 2] =
    [([-0.2, -0.7], [0.05, -0.3]), ([0.1, -0.7], [0.2, -0.55])];
/// The height LongVIL writes for every spawned object's origin.
const SPAWN_Z: f64 = 0.03;
/// How far apart spawned origins are, at least.
const SPAWN_APART: f64 = 0.15;
/// The workspace LongVIL's simulator places in (its `BOUNDS`): every
/// footprint a plan puts down lies inside it.
const REGION: ([f64; 2], [f64; 2]) = ([-0.3, -0.8], [0.3, -0.2]);
/// The gap kept between footprints, at the start and at every placement.
const GAP: f64 = 0.015;
/// The gap kept from a container's walls, which stand taller than what is
/// put down beside them: room for the gripper's fingers and the wrist
/// (the physics finds an arm link in the wall otherwise).
const WALL_GAP: f64 = 0.04;
/// The play an object needs in a container's interior to go in.
const INTO_PLAY: f64 = 0.01;

/// The geometry of a kind, from the stdlib.
#[derive(Clone, Debug)]
pub struct KindGeo {
    /// The extents of its bounding box (x, y, z), metres.
    pub size: [f64; 3],
    /// The extents of a container's inside (x, y, z), metres; `None` for a
    /// solid kind.
    pub interior: Option<[f64; 3]>,
    /// Whether the gripper can pick it up (the `graspable` flag).
    pub graspable: bool,
    /// Whether an object can be put on top of it (the `stackable` flag).
    pub stackable: bool,
    /// Whether objects can be put into it (the `container` flag).
    pub container: bool,
    /// Whether it is opened and shut (the `openable` flag); it starts shut.
    pub openable: bool,
    /// Where the world always puts an object of the kind (the drawer).
    pub fixed: Option<[f64; 3]>,
    /// The centre's height when spawned at [`SPAWN_Z`] (the box's origin
    /// is its floor, pinned to the table).
    pub spawn_centre_z: f64,
}

/// The stdlib's geometry of [`KINDS`].
pub struct Catalog {
    kinds: BTreeMap<String, KindGeo>,
}

impl Catalog {
    /// Compile a scene with one object of every kind and read their
    /// geometry back: the stdlib stays the only place sizes are written.
    pub fn from_stdlib() -> Result<Catalog, String> {
        let mut src = String::from("use std::longvil\nscene catalog {\n");
        for (i, k) in KINDS.iter().enumerate() {
            src.push_str(&format!(
                "  o{i}: {k} {{ at: ({}, 0, {SPAWN_Z}) }}\n",
                i as f64
            ));
        }
        src.push_str("}\n");
        let mut session = Session::new();
        let file = session.add_file("<suite catalog>", src);
        let out = session.compile_with(
            file,
            InputFormat::Grasp,
            CompileOptions {
                verify: false,
                ..CompileOptions::default()
            },
        );
        if out.has_errors() {
            return Err("the stdlib does not declare the suite's kinds".into());
        }
        let kinds = out
            .program
            .objects
            .iter()
            .enumerate()
            .map(|(i, o)| {
                let flag = |f: &str| o.flags.contains(f);
                let at = o.at.unwrap_or([i as f64, 0.0, SPAWN_Z]);
                let fixed = ((at[0] - i as f64).abs() > 1e-9).then_some(at);
                (
                    o.kind.clone(),
                    KindGeo {
                        size: o.size,
                        interior: o.interior,
                        graspable: flag("graspable"),
                        stackable: flag("stackable"),
                        container: flag("container"),
                        openable: flag("openable"),
                        fixed,
                        spawn_centre_z: at[2],
                    },
                )
            })
            .collect();
        Ok(Catalog { kinds })
    }

    /// The geometry of `kind`; `None` for a kind outside [`KINDS`].
    pub fn get(&self, kind: &str) -> Option<&KindGeo> {
        self.kinds.get(kind)
    }
}

/// A planar or vertical relation of a `place`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rel {
    /// `left`: beside the reference, on its −x side.
    Left,
    /// `right`: beside the reference, on its +x side.
    Right,
    /// `front`: beside the reference, on its −y side.
    Front,
    /// `behind`: beside the reference, on its +y side.
    Behind,
    /// `top`: on top of the reference.
    Top,
    /// `into`: inside the reference, a container.
    Into,
}

impl Rel {
    /// The relations that put an object beside its reference on the table.
    pub const PLANAR: [Rel; 4] = [Rel::Left, Rel::Right, Rel::Front, Rel::Behind];

    /// The word task files write in actions and code (`left`, `into`, ...).
    pub fn as_str(self) -> &'static str {
        match self {
            Rel::Left => "left",
            Rel::Right => "right",
            Rel::Front => "front",
            Rel::Behind => "behind",
            Rel::Top => "top",
            Rel::Into => "into",
        }
    }

    /// The opposite direction of a planar relation.
    pub fn opposite(self) -> Rel {
        match self {
            Rel::Left => Rel::Right,
            Rel::Right => Rel::Left,
            Rel::Front => Rel::Behind,
            Rel::Behind => Rel::Front,
            other => other,
        }
    }
}

/// One object of a task.
#[derive(Clone, Debug)]
pub struct Obj {
    /// The name in the task file: colour, then kind (`red cube`).
    pub name: String,
    /// The geometry of its kind.
    pub geo: KindGeo,
    /// Centre of the bounding box.
    pub pos: [f64; 3],
    /// The position the task file gives: the model's origin, as LongVIL
    /// writes it.
    pub written: [f64; 3],
}

impl Obj {
    /// The name as a Python identifier, for code variables.
    pub fn var(&self) -> String {
        self.name.replace(' ', "_")
    }
}

/// One plan action over object indices.
#[derive(Clone, Debug, PartialEq)]
pub enum Action {
    /// Pick up the object at this index of [`Task::objects`].
    Pick(usize),
    /// Place the held object `obj` relative to `reference`.
    Place {
        /// The index of the held object.
        obj: usize,
        /// Where it goes relative to `reference`.
        rel: Rel,
        /// The index of the object it is placed relative to.
        reference: usize,
    },
    /// Open the object at this index (the drawer).
    Open(usize),
    /// Shut the object at this index (the drawer).
    Close(usize),
}

/// A plan step with the code LongVIL's prompts ask for.
#[derive(Clone, Debug)]
pub struct Step {
    /// The plan action.
    pub action: Action,
    /// Its lines of code (`getpos`, `moveto`, then the gripper command); a
    /// plan–code mutant changes these and keeps the action.
    pub code: Vec<String>,
}

/// A generated task.
#[derive(Clone, Debug)]
pub struct Task {
    /// The task's id: `level<L>_<actions>_<class>_<index>`.
    pub id: String,
    /// The level, 1 to 3: the band of its plan's length (see [`level_band`]).
    pub level: u8,
    /// The category its scene and plan are drawn for.
    pub category: Category,
    /// The objects of the scene, in `object_list` order; actions refer to
    /// them by index.
    pub objects: Vec<Obj>,
    /// The plan, one step per action.
    pub steps: Vec<Step>,
}

/// The label a mutant carries in its file (LongVIL's importer ignores
/// fields it does not know).
#[derive(Clone, Debug, Serialize)]
pub struct MutationLabel {
    /// `temporal.swap`, `spatial.reference`, `plan_code.object`, ...
    #[serde(rename = "type")]
    pub kind: String,
    /// The plan step (1-based) the mutation touches.
    pub step: usize,
    /// What the mutation changed, in words (`steps 2 and 3 swapped`).
    pub description: String,
}

#[derive(Serialize)]
struct Xyz {
    x: f64,
    y: f64,
    z: f64,
}

/// The task-JSON schema of LongVILBench, field for field, plus `mutation`.
#[derive(Serialize)]
struct TaskJson<'a> {
    id: &'a str,
    object_list: Vec<&'a str>,
    level: String,
    action_sequences: Vec<String>,
    class: &'static str,
    positions: BTreeMap<&'a str, Xyz>,
    pre_action_sequences: Option<()>,
    code: Vec<&'a str>,
    task_horizon: usize,
    #[serde(skip_serializing_if = "Option::is_none")]
    mutation: Option<&'a MutationLabel>,
}

fn round4(v: f64) -> f64 {
    (v * 1e4).round() / 1e4
}

impl Task {
    /// The plan action in LongVIL's form: `pick('red cube')`,
    /// `place('blue box','into')` (the placed object is implicit).
    pub fn action_text(&self, a: &Action) -> String {
        let name = |i: usize| self.objects.get(i).map_or("?", |o| o.name.as_str());
        match a {
            Action::Pick(o) => format!("pick('{}')", name(*o)),
            Action::Place { rel, reference, .. } => {
                format!("place('{}','{}')", name(*reference), rel.as_str())
            }
            Action::Open(o) => format!("open('{}')", name(*o)),
            Action::Close(o) => format!("close('{}')", name(*o)),
        }
    }

    /// The code of an action, as LongVIL's prompts write it.
    pub fn code_for(&self, a: &Action) -> Vec<String> {
        let obj = |i: usize| self.objects.get(i);
        let grasp = |i: usize, call: &str| match obj(i) {
            Some(o) => vec![
                format!("{}_pos=getpos('{}')", o.var(), o.name),
                format!("moveto({}_pos)", o.var()),
                format!("{call}()"),
            ],
            None => Vec::new(),
        };
        match a {
            Action::Pick(o) => grasp(*o, "pick"),
            Action::Open(o) => grasp(*o, "open"),
            Action::Close(o) => grasp(*o, "close"),
            Action::Place { rel, reference, .. } => match obj(*reference) {
                Some(r) => {
                    let v = format!("{}_{}", r.var(), rel.as_str());
                    vec![
                        format!("{v}=getpos('{}','{}')", r.name, rel.as_str()),
                        format!("moveto({v})"),
                        "place()".to_string(),
                    ]
                }
                None => Vec::new(),
            },
        }
    }

    /// The task file, with a mutation label when it is a mutant.
    pub fn to_json(&self, label: Option<&MutationLabel>) -> String {
        let task = TaskJson {
            id: &self.id,
            object_list: self.objects.iter().map(|o| o.name.as_str()).collect(),
            level: self.level.to_string(),
            action_sequences: self
                .steps
                .iter()
                .map(|s| self.action_text(&s.action))
                .collect(),
            class: self.category.class(),
            positions: self
                .objects
                .iter()
                .map(|o| {
                    (
                        o.name.as_str(),
                        Xyz {
                            x: round4(o.written[0]),
                            y: round4(o.written[1]),
                            z: round4(o.written[2]),
                        },
                    )
                })
                .collect(),
            pre_action_sequences: None,
            code: self
                .steps
                .iter()
                .flat_map(|s| s.code.iter().map(String::as_str))
                .collect(),
            task_horizon: self.steps.len(),
            mutation: label,
        };
        serde_json::to_string_pretty(&task).unwrap_or_default() + "\n"
    }
}

/// What the plan did to one object while it is drawn: the support the
/// generator chose for it (where it is, held or shut, is the executor's).
#[derive(Clone)]
struct St {
    geo: KindGeo,
    /// The object it was stacked on (None: the table).
    on: Option<usize>,
    /// The container it was put into.
    inside: Option<usize>,
}

/// The world while a plan is drawn: the executor's world over the task's
/// scene, compiled once — the reference semantics of `getpos`, `pick`,
/// `place` and `open`, which the generator runs for every action it
/// considers instead of keeping a model of its own — and one [`St`] per
/// object of the task, in order.
#[derive(Clone)]
struct World<'p> {
    program: &'p Program,
    exec: exec::World,
    /// The program's id of each object of the task.
    ids: Vec<ObjectId>,
    st: Vec<St>,
}

/// The room an object takes on the table: its footprint, and for an
/// openable object also the space its lid slides into when opened (+x, by
/// the mean of its extent and interior — the simulated drawer's travel),
/// so that a drawer always has room to open.
fn room(geo: &KindGeo, pos: [f64; 3]) -> ([f64; 2], [f64; 3]) {
    match (geo.openable, geo.interior) {
        (true, Some(int)) => {
            let travel = (geo.size[0] + int[0]) / 2.0;
            (
                [pos[0] + travel / 2.0, pos[1]],
                [geo.size[0] + travel, geo.size[1], geo.size[2]],
            )
        }
        _ => ([pos[0], pos[1]], geo.size),
    }
}

/// Whether footprint a (centre, size) and the room `b` of an object come
/// closer than `gap`.
fn clashes(a: [f64; 2], asz: [f64; 3], b: (&KindGeo, [f64; 3]), gap: f64) -> bool {
    let (bc, bsz) = room(b.0, b.1);
    overlaps(a, asz, bc, bsz, gap)
}

fn overlaps(a: [f64; 2], asz: [f64; 3], b: [f64; 2], bsz: [f64; 3], gap: f64) -> bool {
    (a[0] - b[0]).abs() < (asz[0] + bsz[0]) / 2.0 + gap
        && (a[1] - b[1]).abs() < (asz[1] + bsz[1]) / 2.0 + gap
}

/// The scene of `objs` compiled (no plan, no code, not verified): the
/// program the executor runs the generator's actions in.
fn scene_program(objs: &[Obj]) -> Option<Program> {
    let scene = Task {
        id: "scene".to_string(),
        level: 1,
        category: Category::Blocks,
        objects: objs.to_vec(),
        steps: Vec::new(),
    };
    let mut session = Session::new();
    let file = session.add_file("<scene>", scene.to_json(None));
    let options = CompileOptions {
        verify: false,
        ..CompileOptions::default()
    };
    let out = session.compile_with(file, InputFormat::LongVil, options);
    (!out.has_errors()).then_some(out.program)
}

impl<'p> World<'p> {
    fn new(program: &'p Program, objs: &[Obj]) -> Option<World<'p>> {
        let ids = objs
            .iter()
            .map(|o| program.find_object(&o.name))
            .collect::<Option<Vec<_>>>()?;
        Some(World {
            program,
            exec: exec::World::initial(program).ok()?,
            ids,
            st: objs
                .iter()
                .map(|o| St {
                    geo: o.geo.clone(),
                    on: None,
                    inside: None,
                })
                .collect(),
        })
    }

    /// Where object `o` is (the centre of its bounding box).
    fn pos(&self, o: usize) -> Option<[f64; 3]> {
        self.pos_in(&self.exec, o)
    }

    /// Where object `o` is in `world`, an executor's world of this scene.
    fn pos_in(&self, world: &exec::World, o: usize) -> Option<[f64; 3]> {
        let id = self.ids.get(o)?;
        world.object(*id).map(|s| s.position)
    }

    fn held(&self, o: usize) -> bool {
        self.ids.get(o).is_some_and(|id| self.exec.is_held(*id))
    }

    fn closed(&self, o: usize) -> bool {
        self.ids.get(o).is_some_and(|id| self.exec.is_closed(*id))
    }

    /// The executor's world after `ops` (one code step), and their events;
    /// `None` when the executor refuses them.
    fn run(&self, ops: &[Op]) -> Option<(exec::World, Vec<Event>)> {
        exec::apply(self.program, self.exec.clone(), ops, 1).ok()
    }

    /// The code of a gripper action on `o` (`pick`, `open`, `close`):
    /// `getpos` of the object, `moveto`, the primitive — what
    /// [`Task::code_for`] writes.
    fn grasp_ops(&self, o: usize, primitive: &str) -> Option<Vec<Op>> {
        let span = Span::point(FileId(0), 0);
        Some(vec![
            Op::Getpos {
                dst: Reg(0),
                object: *self.ids.get(o)?,
                relation: None,
                span,
            },
            Op::Moveto { pos: Reg(0), span },
            Op::Call {
                primitive: primitive.to_string(),
                args: Vec::new(),
                span,
            },
        ])
    }

    /// The code of placing the held object `rel` of `r`: `getpos` of the
    /// relation's target, `moveto`, `place()`.
    fn place_ops(&self, r: usize, rel: Rel) -> Option<Vec<Op>> {
        let span = Span::point(FileId(0), 0);
        let relation = self.program.env.relation_key(rel.as_str())?.to_string();
        Some(vec![
            Op::Getpos {
                dst: Reg(0),
                object: *self.ids.get(r)?,
                relation: Some(relation),
                span,
            },
            Op::Moveto { pos: Reg(0), span },
            Op::Call {
                primitive: "place".to_string(),
                args: Vec::new(),
                span,
            },
        ])
    }

    /// Nothing stands on `o`.
    fn clear(&self, o: usize) -> bool {
        self.st.iter().all(|s| s.on != Some(o))
    }

    /// How many objects high the stack whose top is `o` is.
    fn height(&self, o: usize) -> usize {
        let mut height = 1;
        let mut below = self.st.get(o).and_then(|s| s.on);
        while let Some(b) = below {
            height += 1;
            below = self.st.get(b).and_then(|s| s.on);
        }
        height
    }

    /// A footprint of `size` at `at` lies in the region and clear of every
    /// object but the held one.
    fn free_spot(&self, at: [f64; 2], size: [f64; 3]) -> bool {
        let ([x0, y0], [x1, y1]) = REGION;
        let inside_region = at[0] - size[0] / 2.0 >= x0
            && at[0] + size[0] / 2.0 <= x1
            && at[1] - size[1] / 2.0 >= y0
            && at[1] + size[1] / 2.0 <= y1;
        inside_region
            && self.st.iter().enumerate().all(|(o, s)| {
                let gap = if s.geo.container { WALL_GAP } else { GAP };
                self.held(o)
                    || self
                        .pos(o)
                        .is_some_and(|pos| !clashes(at, size, (&s.geo, pos), gap))
            })
    }
}

/// The suite's levels: LongVIL's bands of 1–4, 5–8 and 9–18 actions.
pub fn level_band(level: u8) -> (usize, usize) {
    match level {
        1 => (1, 4),
        2 => (5, 8),
        _ => (9, 18),
    }
}

/// Draw the objects of a task and their start positions.
fn draw_scene(rng: &mut Rng, cat: &Catalog, category: Category, level: u8) -> Option<Vec<Obj>> {
    let kinds = draw_kinds(rng, category, level)?;
    let with_drawer = kinds
        .iter()
        .any(|(_, k)| cat.get(k).is_some_and(|g| g.fixed.is_some()));
    let mut objs: Vec<Obj> = Vec::new();
    for (color, kind) in kinds {
        let geo = cat.get(&kind)?.clone();
        let name = format!("{color} {kind}");
        if let Some(at) = geo.fixed {
            let written = [at[0], at[1], 0.0];
            objs.push(Obj {
                name,
                pos: at,
                written,
                geo,
            });
            continue;
        }
        let [x, y] = spawn_spot(rng, &objs, &geo, with_drawer)?;
        objs.push(Obj {
            name,
            pos: [x, y, geo.spawn_centre_z],
            written: [x, y, SPAWN_Z],
            geo,
        });
    }
    Some(objs)
}

/// The (colour, kind) of each object of a task: its containers first (the
/// largest, placed before the rest), then distinct objects of the
/// category, more at higher levels.
fn draw_kinds(rng: &mut Rng, category: Category, level: u8) -> Option<Vec<(String, String)>> {
    let mut kinds: Vec<(String, String)> = Vec::new();
    let pool_size = match level {
        1 => rng.between(2, 4),
        2 => rng.between(3, 5),
        _ => rng.between(4, 6),
    };
    let (kind_pool, colors) = match category {
        Category::Blocks | Category::Cleanup => (BLOCK_KINDS, BLOCK_COLORS),
        Category::Vegetables => (PRODUCE_KINDS, PRODUCE_COLORS),
    };
    match category {
        Category::Blocks => {}
        Category::Cleanup => {
            if rng.chance(0.5) {
                kinds.push(("white".into(), "drawer".into()));
            }
            kinds.push(("brown".into(), "box".into()));
        }
        Category::Vegetables => kinds.push(("brown".into(), "box".into())),
    }
    let target = kinds.len() + pool_size;
    let mut guard = 0;
    while kinds.len() < target && guard < 100 {
        guard += 1;
        let kind = rng.pick(kind_pool)?.to_string();
        let color = rng.pick(colors)?.to_string();
        if kinds.iter().any(|(c, k)| *c == color && *k == kind) {
            continue;
        }
        kinds.push((color, kind));
    }
    Some(kinds)
}

/// A start spot for an object of geometry `geo` among those already placed
/// (`objs`): in the spawn region (one of those beside the drawer when
/// there is one), apart from the others, clear of the drawer and of
/// containers' walls; `None` after 500 draws.
fn spawn_spot(rng: &mut Rng, objs: &[Obj], geo: &KindGeo, with_drawer: bool) -> Option<[f64; 2]> {
    for _ in 0..500 {
        let ([x0, y0], [x1, y1]) = if with_drawer {
            let region = rng.below(SPAWN_WITH_DRAWER.len());
            *SPAWN_WITH_DRAWER.get(region)?
        } else {
            SPAWN
        };
        let (x, y) = (rng.range(x0, x1), rng.range(y0, y1));
        let apart = objs.iter().all(|o| {
            o.geo.fixed.is_some() || (o.written[0] - x).hypot(o.written[1] - y) > SPAWN_APART
        });
        // Nothing spawns where it would overlap the drawer or its
        // panel, or (grasp's own rule, beyond LongVIL's spawner) within
        // reach of the gripper's fingers of a container's walls.
        let clear = objs.iter().all(|o| {
            let pos = [x, y, geo.spawn_centre_z];
            if o.geo.fixed.is_some() {
                !clashes([x, y], geo.size, (&o.geo, o.pos), GAP)
            } else if o.geo.container || geo.container {
                !clashes([x, y], geo.size, (&o.geo, o.pos), WALL_GAP)
                    && !clashes([o.pos[0], o.pos[1]], o.geo.size, (geo, pos), WALL_GAP)
            } else {
                true
            }
        });
        if apart && clear {
            return Some([x, y]);
        }
    }
    None
}

/// One pick and place added to `plan` and run in `w`: a graspable object
/// on top of its pile (not the one moved last), and one of the placements
/// the executor allows for it, into a container with probability
/// `favour_into` when there is one; the object moved, or `None` when no
/// object can be moved.
fn draw_pick_place(
    rng: &mut Rng,
    w: &mut World,
    plan: &mut Vec<Action>,
    last_moved: Option<usize>,
    favour_into: f64,
) -> Option<usize> {
    let mut order: Vec<usize> = (0..w.st.len())
        .filter(|&i| {
            w.st.get(i)
                .is_some_and(|s| s.geo.graspable && s.inside.is_none())
                && w.clear(i)
                && Some(i) != last_moved
        })
        .collect();
    rng.shuffle(&mut order);
    for h in order {
        let hs = w.st.get(h)?.geo.size;
        let Some((picked, _)) = w.run(&w.grasp_ops(h, "pick")?) else {
            continue;
        };
        let holding = World {
            exec: picked,
            ..w.clone()
        };
        let mut options = placements(&holding, h, hs);
        if options.is_empty() {
            continue;
        }
        // Containers are what cleanup and sorting are about.
        let into: Vec<_> = options
            .iter()
            .filter(|o| o.0 == Rel::Into)
            .cloned()
            .collect();
        if !into.is_empty() && rng.chance(favour_into) {
            options = into;
        }
        let i = rng.below(options.len());
        if i >= options.len() {
            return None;
        }
        let (rel, r, after) = options.swap_remove(i);
        plan.push(Action::Pick(h));
        plan.push(Action::Place {
            obj: h,
            rel,
            reference: r,
        });
        w.exec = after;
        let s = w.st.get_mut(h)?;
        s.on = (rel == Rel::Top).then_some(r);
        s.inside = (rel == Rel::Into).then_some(r);
        return Some(h);
    }
    None
}

/// Every placement of the held object `h` (of size `hs`) the generator
/// offers now, with the world after it: the executor computes where it
/// lands (the relation's target, the surface it comes to rest on) and
/// refuses what cannot be done; the generator's own rules (beyond what the
/// executor checks) keep the tasks plausible and checkable — a planar
/// target free and on the table's region, towers of at most three, a
/// container's pile below its rim and its drawer's panel.
fn placements(w: &World, h: usize, hs: [f64; 3]) -> Vec<(Rel, usize, exec::World)> {
    let mut out = Vec::new();
    for (r, ref_st) in w.st.iter().enumerate() {
        if w.held(r) {
            continue;
        }
        let Some(rpos) = w.pos(r) else { continue };
        let rsize = ref_st.geo.size;
        let landing = |rel: Rel| -> Option<(exec::World, [f64; 3], Support)> {
            let (after, events) = w.run(&w.place_ops(r, rel)?)?;
            let at = w.pos_in(&after, h)?;
            let support = events.iter().find_map(|e| match e {
                Event::Place { support, .. } => Some(*support),
                _ => None,
            })?;
            Some((after, at, support))
        };
        // Next to an object standing on the table.
        if ref_st.on.is_none() && ref_st.inside.is_none() {
            for rel in Rel::PLANAR {
                // The target lies 0.1 m beyond touching, so the relation
                // holds there; only the spot must be free.
                if let Some((after, at, Support::Table)) = landing(rel) {
                    if w.free_spot([at[0], at[1]], hs) {
                        out.push((rel, r, after));
                    }
                }
            }
        }
        // On top of a clear, stackable object (towers of at most three).
        if ref_st.geo.stackable
            && !ref_st.geo.container
            && ref_st.inside.is_none()
            && w.clear(r)
            && w.height(r) < 3
        {
            if let Some((after, _, _)) = landing(Rel::Top) {
                out.push((Rel::Top, r, after));
            }
        }
        // Into an open container it fits, while the pile stays below the rim.
        if let (true, false, Some(int)) = (ref_st.geo.container, w.closed(r), ref_st.geo.interior) {
            // A centimetre of play: what fits exactly lands on the rim.
            let fits = hs[0] + INTO_PLAY <= int[0] && hs[1] + INTO_PLAY <= int[1];
            if !fits {
                continue;
            }
            let Some((after, at, support)) = landing(Rel::Into) else {
                continue;
            };
            // What it lands on in the pile must carry (the executor piles
            // anything on anything in a bin; a real object slides off a
            // prism's ridge).
            let carries = match support {
                Support::On(o) => w
                    .ids
                    .iter()
                    .position(|id| *id == o)
                    .and_then(|i| w.st.get(i))
                    .is_some_and(|s| s.geo.stackable),
                Support::Into(_) | Support::Table => true,
            };
            let pile = at[2] - hs[2] / 2.0;
            let rim = rpos[2] + rsize[2] / 2.0;
            // What goes into a drawer stays below its panel, or the drawer
            // no longer shuts (the physics finds it in the panel's way).
            let below_panel = !ref_st.geo.openable || pile + hs[2] + 0.01 < rim;
            if carries && below_panel && pile + 0.01 < rim {
                out.push((Rel::Into, r, after));
            }
        }
    }
    out
}

/// Draw the plan of a task: `n` actions (a pick and its place are two).
fn draw_plan(rng: &mut Rng, objs: &[Obj], category: Category, n: usize) -> Option<Vec<Action>> {
    let program = scene_program(objs)?;
    let mut w = World::new(&program, objs)?;
    let mut plan = Vec::new();
    let mut budget = n;
    // A task with a drawer opens it first and, when the budget is odd after
    // that, shuts it at the end.
    let drawer = objs.iter().position(|o| o.geo.openable).filter(|_| n >= 3);
    let mut shut_at_end = false;
    if let Some(d) = drawer {
        plan.push(Action::Open(d));
        w.exec = w.run(&w.grasp_ops(d, "open")?)?.0;
        budget -= 1;
        shut_at_end = budget % 2 == 1;
    }
    let pairs = (budget - usize::from(shut_at_end)) / 2;
    let mut last_moved = None;
    let favour_into = match category {
        Category::Blocks => 0.0,
        Category::Cleanup => 0.6,
        Category::Vegetables => 0.75,
    };
    for _ in 0..pairs {
        last_moved = Some(draw_pick_place(
            rng,
            &mut w,
            &mut plan,
            last_moved,
            favour_into,
        )?);
    }
    if shut_at_end {
        plan.push(Action::Close(drawer?));
    }
    Some(plan)
}

/// Whether a task checks with no diagnostic at all.
pub fn verifies(text: &str) -> bool {
    let mut session = Session::new();
    let file = session.add_file("<generated>", text.to_string());
    let out = session.compile_with(file, InputFormat::LongVil, CompileOptions::default());
    out.diagnostics.is_empty()
}

/// Draw one task; `None` when the stream could not give one in its tries.
fn draw_task(
    rng: &mut Rng,
    cat: &Catalog,
    category: Category,
    level: u8,
    index: usize,
) -> Option<Task> {
    let (lo, hi) = level_band(level);
    for _ in 0..50 {
        let Some(objs) = draw_scene(rng, cat, category, level) else {
            continue;
        };
        // Without a drawer to shut, a plan is pick–place pairs.
        let n = if objs.iter().any(|o| o.geo.openable) {
            rng.between(lo.max(2), hi)
        } else {
            2 * rng.between(lo.div_ceil(2), hi / 2)
        };
        let Some(plan) = draw_plan(rng, &objs, category, n) else {
            continue;
        };
        let mut task = Task {
            id: format!("level{level}_{}_{}_{index}", plan.len(), category.class()),
            level,
            category,
            objects: objs,
            steps: Vec::new(),
        };
        task.steps = plan
            .into_iter()
            .map(|a| Step {
                code: task.code_for(&a),
                action: a,
            })
            .collect();
        if verifies(&task.to_json(None)) {
            return Some(task);
        }
    }
    None
}

/// The suite of a seed: `per_level` tasks for each of the three levels,
/// the three categories in turn.
pub fn generate(seed: u64, per_level: usize) -> Result<Vec<Task>, String> {
    let cat = Catalog::from_stdlib()?;
    let mut tasks = Vec::new();
    for level in 1..=3u8 {
        for i in 0..per_level {
            // The categories in turn over the whole suite: 50 each of 150.
            let n = usize::from(level - 1) * per_level + i;
            let category = *Category::ALL.get(n % 3).unwrap_or(&Category::Blocks);
            let mut rng = Rng::derive(seed, &format!("task/{level}/{i}"));
            let task = draw_task(&mut rng, &cat, category, level, i).ok_or_else(|| {
                format!("could not draw task {i} of level {level} for seed {seed}")
            })?;
            tasks.push(task);
        }
    }
    Ok(tasks)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::indexing_slicing)]
    use super::*;

    /// What ops do, without their spans, registers numbered in the order
    /// they first occur.
    fn shape(ops: &[Op]) -> Vec<String> {
        let mut regs: Vec<Reg> = Vec::new();
        let mut reg = |r: &Reg| match regs.iter().position(|x| x == r) {
            Some(i) => i,
            None => {
                regs.push(*r);
                regs.len() - 1
            }
        };
        ops.iter()
            .map(|op| match op {
                Op::Getpos {
                    dst,
                    object,
                    relation,
                    ..
                } => format!("r{} = getpos({}, {relation:?})", reg(dst), object.0),
                Op::Moveto { pos, .. } => format!("moveto(r{})", reg(pos)),
                Op::Call {
                    primitive, args, ..
                } => format!("{primitive}({args:?})"),
            })
            .collect()
    }

    /// The generator runs the executor on ops it builds itself
    /// (`World::grasp_ops`, `World::place_ops`) and writes the code as
    /// text (`Task::code_for`): the two must be one program. Each step's
    /// ops are compared with the ops the compiler lowers from the code the
    /// task file holds.
    #[test]
    fn the_ops_the_generator_runs_are_the_ops_the_compiler_reads_from_its_code() {
        let mut steps = 0;
        for seed in [1, 2, 3] {
            for task in generate(seed, 3).unwrap() {
                let mut session = Session::new();
                let file = session.add_file("<task>", task.to_json(None));
                let options = CompileOptions {
                    verify: false,
                    ..CompileOptions::default()
                };
                let out = session.compile_with(file, InputFormat::LongVil, options);
                assert!(!out.has_errors(), "{}", task.id);
                let program = out.program;
                let w = World::new(&program, &task.objects).unwrap();
                assert_eq!(program.code.len(), task.steps.len(), "{}", task.id);
                for (step, code) in task.steps.iter().zip(&program.code) {
                    let ops = match step.action {
                        Action::Pick(o) => w.grasp_ops(o, "pick"),
                        Action::Open(o) => w.grasp_ops(o, "open"),
                        Action::Close(o) => w.grasp_ops(o, "close"),
                        Action::Place { rel, reference, .. } => w.place_ops(reference, rel),
                    };
                    assert_eq!(
                        shape(&ops.unwrap()),
                        shape(&code.ops),
                        "{} step {}",
                        task.id,
                        code.number
                    );
                    steps += 1;
                }
            }
        }
        assert!(steps > 50, "only {steps} steps compared");
    }
}
