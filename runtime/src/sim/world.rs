//! The physical tabletop: rapier3d bodies for the scene, the kinematic UR5e
//! that moves through them, and the primitive motions.
//!
//! Physics runs in f32 (rapier3d's default); the arm's kinematics in f64.
//! The arm's links are not physical colliders: they are capsules posed by
//! forward kinematics every [`COLLISION_EVERY`] ticks and tested against the
//! scene's colliders, so an arm that sweeps through an object is reported
//! (a finding naming the step and the object) instead of silently shoving
//! it. The gripper holds an object by a fixed joint between a kinematic
//! "hand" body at the TCP and the object, created at `pick` and removed at
//! `place`, as PyBullet users do; the carried object is dynamic and collides
//! with everything.

use super::kinematics::{tool_down, Arm, Joints};
use super::{Finding, SimError, SimFault, SimFinding, SimOptions, Unit};
use crate::exec::{ObjectState, World};
use crate::metrics::TimedPose;
use grasp_compiler::ir::{Object, ObjectId, Program};
use grasp_compiler::source::Span;
use nalgebra::Isometry3;
use rapier3d::parry::bounding_volume::{Aabb, BoundingVolume};
use rapier3d::parry::query;
use rapier3d::parry::shape::Capsule;
use rapier3d::parry::shape::Shape as _;
use rapier3d::prelude::*;
use std::collections::BTreeSet;

/// Friction of every collider (the PyBullet reference uses 0.8).
pub const FRICTION: f32 = 0.8;
/// The arm's link capsules are tested against the scene every this many
/// ticks.
pub const COLLISION_EVERY: u64 = 4;
/// Radius of the arm link capsules (the UR5e's links are 45–60 mm
/// thick; a slim 40 mm keeps close-by objects from being reported).
pub const LINK_RADIUS: f64 = 0.04;
/// Radius of the gripper capsule, from 1 cm above the TCP to the flange.
pub const GRIPPER_RADIUS: f64 = 0.025;
/// Gap between a carried object's bottom and the surface under it where the
/// gripper stops before releasing (as the reference releases 0.5 mm above
/// the support; 3 mm keeps a carried object off a slightly tilted support).
pub const RELEASE_GAP: f64 = 0.003;
/// Height above everything on the table at which the arm travels
/// horizontally (plus the carried object's height).
pub const TRAVEL_CLEARANCE: f64 = 0.04;
/// Largest joint change in one control tick before the motion is called a
/// jump through a singularity (radians).
pub const MAX_JOINT_STEP: f64 = 0.3;
/// A straight TCP path that would pass closer than this to the base's
/// vertical axis goes round it instead (interpolated in polar coordinates
/// about the axis): with the gripper pointing down the UR5e cannot reach
/// the cylinder around its own axis (its shoulder offset is 0.13 m), and
/// tasks whose objects lie on both sides of the base would cross it.
pub const AXIS_CLEARANCE: f64 = 0.25;
/// Thickness of a drawer's sliding top panel, metres.
pub const LID_THICKNESS: f64 = 0.008;

fn v3(p: [f64; 3]) -> Vector {
    Vector::new(p[0] as f32, p[1] as f32, p[2] as f32)
}

fn a3(v: Vector) -> [f64; 3] {
    [f64::from(v.x), f64::from(v.y), f64::from(v.z)]
}

fn to_pose(iso: &Isometry3<f64>) -> Pose {
    let t = iso.translation.vector;
    let q = iso.rotation.coords;
    Pose::from_parts(
        Vector::new(t.x as f32, t.y as f32, t.z as f32),
        Rotation::from_xyzw(q.x as f32, q.y as f32, q.z as f32, q.w as f32),
    )
}

/// A drawer's sliding top panel on its prismatic joint.
#[derive(Debug, Clone, Copy)]
pub struct Lid {
    pub body: RigidBodyHandle,
    pub joint: ImpulseJointHandle,
    /// How far the panel slides away from the robot (+x) to open: far
    /// enough to uncover the whole interior.
    pub travel: f64,
    /// The panel's x when closed.
    pub x0: f64,
}

/// One scene object in the physics world.
#[derive(Debug, Clone)]
pub struct SimObject {
    pub body: RigidBodyHandle,
    pub colliders: Vec<ColliderHandle>,
    pub lid: Option<Lid>,
    pub size: [f64; 3],
}

/// What the carried object is attached by.
#[derive(Debug, Clone, Copy)]
pub struct Carry {
    pub object: ObjectId,
    pub joint: ImpulseJointHandle,
}

/// The physics world, the arm and the bookkeeping of a run.
pub struct Scene<'p> {
    /// The checked program being simulated.
    pub program: &'p Program,
    /// How the run is simulated and compared.
    pub opts: SimOptions,
    /// The rapier3d world: the table, the objects' bodies and joints, and the hand.
    pub pw: PhysicsWorld,
    /// The physics bodies of the scene objects, in the order of `Program::objects`.
    pub objects: Vec<SimObject>,
    /// The table's collider: a 3 m × 3 m slab whose top face is at z = 0.
    pub table: ColliderHandle,
    /// The kinematic body at the TCP that a carried object is jointed to.
    pub hand: RigidBodyHandle,
    /// The UR5e's base pose and tool.
    pub arm: Arm,
    /// Where the arm's base stands on the table (x, y).
    pub base: [f64; 2],
    /// Where the TCP started, gripper down.
    pub start: [f64; 3],
    /// The arm's current joint angles, radians.
    pub q: Joints,
    /// The carried object and its joint to the hand; `None` when the gripper is empty.
    pub carry: Option<Carry>,
    /// The facts of state predicates (`is_on(tap)`): they have no body, so
    /// they are the symbolic executor's after each step.
    pub facts: BTreeSet<(String, Vec<ObjectId>)>,
    /// Physics steps taken.
    pub ticks: u64,
    /// The TCP poses sampled so far, at [`SimOptions::sample_hz`].
    pub samples: Vec<TimedPose>,
    /// Divergences and arm collisions found so far, in order.
    pub findings: Vec<Finding>,
    /// (step, object) pairs already reported as arm collisions.
    reported: BTreeSet<(u32, usize)>,
    /// The code step and operation span being executed (for messages).
    pub step: u32,
    /// The span of the operation being executed.
    pub span: Span,
    /// What `step` counts: code steps, or lines in a replay.
    pub counts: Unit,
    sample_every: u64,
}

impl<'p> Scene<'p> {
    /// Build the table, the objects and the arm at its start pose.
    pub fn new(program: &'p Program, opts: SimOptions) -> Result<Scene<'p>, Box<SimError>> {
        let mut pw = PhysicsWorld::new();
        pw.gravity = Vector::new(0.0, 0.0, -9.81);
        pw.integration_parameters.dt = opts.dt as f32;
        let table_body = pw.insert_body(RigidBodyBuilder::fixed());
        let table = pw.insert_collider(
            ColliderBuilder::cuboid(1.5, 1.5, 0.05)
                .translation(Vector::new(0.0, 0.0, -0.05))
                .friction(FRICTION),
            Some(table_body),
        );
        let mut objects = Vec::with_capacity(program.objects.len());
        for o in &program.objects {
            objects.push(build_object(&mut pw, o)?);
        }
        let hand = pw.insert_body(RigidBodyBuilder::kinematic_position_based());
        let Some(robot) = program.env.robot.as_deref() else {
            return Err(SimError::new(0, Span::default(), SimFault::NoRobot));
        };
        let arm = Arm::on(robot);
        let start_at = opts.start.unwrap_or(robot.home);
        let start = tool_down(start_at);
        let Some(q) = arm.ik(&start, &super::kinematics::HOME) else {
            let fault = SimFault::StartUnreachable { at: start_at };
            return Err(SimError::new(0, Span::default(), fault));
        };
        if let Some(b) = pw.bodies.get_mut(hand) {
            b.set_position(to_pose(&arm.fk(&q)), true);
        }
        let sample_every = ((1.0 / opts.sample_hz) / opts.dt).round().max(1.0) as u64;
        let mut scene = Scene {
            program,
            opts,
            pw,
            objects,
            table,
            hand,
            arm,
            base: [robot.base[0], robot.base[1]],
            start: start_at,
            q,
            carry: None,
            facts: crate::exec::initial_facts(program),
            ticks: 0,
            samples: Vec::new(),
            findings: Vec::new(),
            reported: BTreeSet::new(),
            step: 0,
            span: Span::default(),
            counts: Unit::Step,
            sample_every,
        };
        scene.check_interpenetration()?;
        scene.sample();
        Ok(scene)
    }

    fn name(&self, o: usize) -> &'p str {
        self.program.object_name(ObjectId(o))
    }

    /// Objects that start inside each other (or inside the table) by more
    /// than 1 mm.
    fn check_interpenetration(&self) -> Result<(), Box<SimError>> {
        let mut all: Vec<(Option<usize>, ColliderHandle)> = vec![(None, self.table)];
        for (i, o) in self.objects.iter().enumerate() {
            all.extend(o.colliders.iter().map(|c| (Some(i), *c)));
        }
        for (k, (oa, ca)) in all.iter().enumerate() {
            for (ob, cb) in all.iter().skip(k + 1) {
                if oa == ob {
                    continue;
                }
                let (Some(a), Some(b)) = (self.pw.colliders.get(*ca), self.pw.colliders.get(*cb))
                else {
                    continue;
                };
                let depth =
                    match query::contact(a.position(), a.shape(), b.position(), b.shape(), 0.0) {
                        Ok(Some(c)) => -c.dist,
                        _ => 0.0,
                    };
                if depth > 0.001 {
                    let name = |o: &Option<usize>| o.map(|i| self.name(i).to_string());
                    let span = oa
                        .or(*ob)
                        .and_then(|i| self.program.objects.get(i))
                        .map_or(Span::default(), |o| o.span);
                    let fault = SimFault::Interpenetrating {
                        first: name(oa),
                        second: name(ob),
                        depth: f64::from(depth),
                    };
                    return Err(SimError::new(0, span, fault));
                }
            }
        }
        Ok(())
    }

    /// The TCP position.
    pub fn tcp(&self) -> [f64; 3] {
        let t = self.arm.fk(&self.q).translation.vector;
        [t.x, t.y, t.z]
    }

    /// Simulated seconds so far.
    pub fn time(&self) -> f64 {
        self.ticks as f64 * self.opts.dt
    }

    fn sample(&mut self) {
        let tcp = self.arm.fk(&self.q);
        let t = tcp.translation.vector;
        let q = tcp.rotation.coords;
        let r6 = |v: f64| (v * 1e6).round() / 1e6 + 0.0;
        self.samples.push(TimedPose {
            t: r6(self.time()),
            position: [r6(t.x), r6(t.y), r6(t.z)],
            quaternion: [r6(q.x), r6(q.y), r6(q.z), r6(q.w)],
        });
    }

    /// One physics step with the hand at the current TCP.
    pub fn tick(&mut self) -> Result<(), Box<SimError>> {
        if self.ticks >= self.opts.step_budget {
            let fault = SimFault::StepBudget {
                budget: self.opts.step_budget,
                seconds: self.time(),
                unit: self.counts,
            };
            return Err(SimError::new(self.step, self.span, fault));
        }
        let pose = to_pose(&self.arm.fk(&self.q));
        if let Some(b) = self.pw.bodies.get_mut(self.hand) {
            b.set_next_kinematic_position(pose);
        }
        self.pw.step();
        self.ticks += 1;
        if self.ticks % self.sample_every == 0 {
            self.sample();
        }
        if self.ticks % COLLISION_EVERY == 0 {
            self.check_arm_collisions(None);
        }
        Ok(())
    }

    /// Record a final sample (when the last tick did not).
    pub fn finish_samples(&mut self) {
        if self.ticks % self.sample_every != 0 {
            self.sample();
        }
    }

    /// Arm link capsules against every object collider but the carried
    /// object's (and `except`'s); each object hit is a finding, once per
    /// step.
    fn check_arm_collisions(&mut self, except: Option<usize>) {
        let capsules = self.arm_capsules();
        let carried = self.carry.map(|c| c.object.0);
        let hits: Vec<usize> = (0..self.objects.len())
            .filter(|i| {
                Some(*i) != carried
                    && Some(*i) != except
                    && !self.reported.contains(&(self.step, *i))
            })
            .filter(|i| self.hit_by(*i, &capsules))
            .collect();
        for i in hits {
            self.reported.insert((self.step, i));
            let fact = SimFinding::ArmHits {
                unit: self.counts,
                object: self.name(i).to_string(),
                tcp: self.tcp(),
            };
            self.findings.push(Finding::new(self.step, self.span, fact));
        }
    }

    /// The arm's link capsules in its current pose, with their AABBs: the
    /// links from the shoulder to wrist 3, and the gripper.
    fn arm_capsules(&self) -> Vec<(Capsule, Aabb)> {
        let f = self.arm.frames(&self.q);
        let pts: Vec<[f64; 3]> = f
            .iter()
            .map(|i| {
                let t = i.translation.vector;
                [t.x, t.y, t.z]
            })
            .collect();
        let mut capsules: Vec<Capsule> = Vec::new();
        // Shoulder to wrist 3 (frames 1..=6); the base column is on the table.
        for w in pts.windows(2).skip(1).take(5) {
            if let [a, b] = w {
                capsules.push(Capsule::new(v3(*a), v3(*b), LINK_RADIUS as f32));
            }
        }
        // The gripper: from 1 cm above the TCP up to the flange.
        let tcp = self.arm.fk(&self.q);
        let up = tcp.rotation * nalgebra::Vector3::new(0.0, 0.0, -1.0);
        let lo = tcp.translation.vector + up * (0.01 + GRIPPER_RADIUS);
        let hi = tcp.translation.vector + up * self.arm.tool_length;
        capsules.push(Capsule::new(
            v3([lo.x, lo.y, lo.z]),
            v3([hi.x, hi.y, hi.z]),
            GRIPPER_RADIUS as f32,
        ));
        capsules
            .into_iter()
            .map(|c| {
                let bb = c.compute_aabb(&Pose::IDENTITY);
                (c, bb)
            })
            .collect()
    }

    /// Whether a capsule goes more than 2 mm into a collider of object `i`.
    fn hit_by(&self, i: usize, capsules: &[(Capsule, Aabb)]) -> bool {
        let Some(o) = self.objects.get(i) else {
            return false;
        };
        self.colliders_of(o).into_iter().any(|c| {
            let Some(col) = self.pw.colliders.get(c) else {
                return false;
            };
            let bb = col.compute_aabb();
            capsules.iter().any(|(cap, cap_bb)| {
                bb.intersects(cap_bb)
                    && matches!(
                        query::contact(&Pose::IDENTITY, cap, col.position(), col.shape(), 0.0),
                        Ok(Some(ct)) if ct.dist < -0.002
                    )
            })
        })
    }

    /// The colliders of object `o`: its own and its lid's.
    fn colliders_of(&self, o: &SimObject) -> Vec<ColliderHandle> {
        let mut handles = o.colliders.clone();
        if let Some(l) = o.lid {
            if let Some(b) = self.pw.bodies.get(l.body) {
                handles.extend(b.colliders().iter().copied());
            }
        }
        handles
    }

    /// `what` cannot bring the TCP to `p`, gripper down.
    fn unreachable(&self, p: [f64; 3], what: &'static str) -> Box<SimError> {
        let fault = SimFault::Unreachable {
            primitive: what,
            at: p,
        };
        SimError::new(self.step, self.span, fault)
    }

    /// A straight line of the TCP to `p` at the bounded speed, IK every
    /// tick; `during` runs before each tick with the fraction done.
    fn line(
        &mut self,
        p: [f64; 3],
        what: &'static str,
        during: impl FnMut(&mut Scene<'p>, f64),
    ) -> Result<(), Box<SimError>> {
        let path = Path::straight(self.tcp(), p);
        self.along(path, what, during)
    }

    /// The travel of `moveto` across the table to `p`: a straight line, or
    /// an arc round the base's axis when the line would pass too near it
    /// (see [`Path::new`]).
    fn travel(&mut self, p: [f64; 3], what: &'static str) -> Result<(), Box<SimError>> {
        let path = Path::new(self.tcp(), p, self.base);
        self.along(path, what, |_, _| ())
    }

    /// Move the TCP along `path` at the bounded speed, IK every tick.
    fn along(
        &mut self,
        path: Path,
        what: &'static str,
        mut during: impl FnMut(&mut Scene<'p>, f64),
    ) -> Result<(), Box<SimError>> {
        let per_tick = self.opts.speed * self.opts.dt;
        let n = (path.length() / per_tick).ceil().max(1.0) as u64;
        for k in 1..=n {
            let s = k as f64 / n as f64;
            let x = path.at(s);
            let target = tool_down(x);
            let q = self
                .arm
                .ik_from(&target, &self.q, 30)
                .or_else(|| self.arm.ik(&target, &self.q))
                .ok_or_else(|| self.unreachable(x, what))?;
            let jump = q
                .iter()
                .zip(&self.q)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            if jump > MAX_JOINT_STEP {
                let fault = SimFault::Singularity {
                    primitive: what,
                    near: x,
                    jump,
                };
                return Err(SimError::new(self.step, self.span, fault));
            }
            self.q = q;
            during(self, s);
            self.tick()?;
        }
        Ok(())
    }

    /// Stand still for `seconds`.
    pub fn dwell(&mut self, seconds: f64) -> Result<(), Box<SimError>> {
        let n = (seconds / self.opts.dt).round() as u64;
        for _ in 0..n {
            self.tick()?;
        }
        Ok(())
    }

    /// Step until every dynamic body is at rest (12 ticks in a row under
    /// 5 mm/s and 0.05 rad/s), at least `min` and at most `max` seconds.
    pub fn settle(&mut self, min: f64, max: f64) -> Result<(), Box<SimError>> {
        let (nmin, nmax) = (
            (min / self.opts.dt).round() as u64,
            (max / self.opts.dt).round() as u64,
        );
        let mut calm = 0;
        for k in 0..nmax {
            self.tick()?;
            let moving = self.pw.bodies.iter().any(|(_, b)| {
                b.is_dynamic() && (b.linvel().length() > 0.005 || b.angvel().length() > 0.05)
            });
            calm = if moving { 0 } else { calm + 1 };
            if k + 1 >= nmin && calm >= 12 {
                break;
            }
        }
        Ok(())
    }

    /// The AABB (min, max) of every collider of the scene but those of
    /// `skip`, with the object each belongs to.
    fn aabbs(&self, skip: Option<usize>) -> Vec<(usize, [f64; 3], [f64; 3])> {
        let mut out = Vec::new();
        for (i, o) in self.objects.iter().enumerate() {
            if Some(i) == skip {
                continue;
            }
            for c in self.colliders_of(o) {
                if let Some(col) = self.pw.colliders.get(c) {
                    let bb = col.compute_aabb();
                    out.push((i, a3(bb.mins), a3(bb.maxs)));
                }
            }
        }
        out
    }

    /// The highest collider top under the footprint of half extents
    /// `(hx, hy)` centred at (x, y), or the table (0).
    fn surface_below(&self, x: f64, y: f64, hx: f64, hy: f64, skip: Option<usize>) -> f64 {
        self.aabbs(skip)
            .into_iter()
            .filter(|(_, lo, hi)| {
                x + hx > lo[0] && x - hx < hi[0] && y + hy > lo[1] && y - hy < hi[1]
            })
            .map(|(_, _, hi)| hi[2])
            .fold(0.0, f64::max)
    }

    /// `moveto(p)`: up to the travel height, across, and down (a straight
    /// line when the target is right above or below). The TCP never goes
    /// below the surface under it (a carried object stops [`RELEASE_GAP`]
    /// above it), where the symbolic executor lets a target lie inside the
    /// support (`getpos(b, left)` is at the table top).
    pub fn moveto(&mut self, p: [f64; 3]) -> Result<(), Box<SimError>> {
        self.approach(p, "moveto")?;
        self.dwell(self.opts.dwell)
    }

    /// `follow(f)`: to the first waypoint as `moveto` goes, then from
    /// waypoint to waypoint in straight lines, tool (camera) down.
    pub fn follow(&mut self, waypoints: &[[f64; 3]]) -> Result<(), Box<SimError>> {
        let Some((first, rest)) = waypoints.split_first() else {
            return Ok(());
        };
        self.approach(*first, "follow")?;
        for w in rest {
            self.line(*w, "follow", |_, _| ())?;
        }
        self.dwell(self.opts.dwell)
    }

    /// Up to the travel height, across and down to `p` (see `moveto`).
    fn approach(&mut self, p: [f64; 3], what: &'static str) -> Result<(), Box<SimError>> {
        let carried = self.carry.map(|c| c.object.0);
        let (hx, hy, hz) = carried
            .and_then(|c| self.objects.get(c))
            .map_or((0.002, 0.002, 0.0), |o| {
                (o.size[0] / 2.0, o.size[1] / 2.0, o.size[2])
            });
        let floor = self.surface_below(p[0], p[1], hx, hy, carried);
        let gap = if carried.is_some() { RELEASE_GAP } else { 0.0 };
        let target = [p[0], p[1], p[2].max(floor + hz + gap)];
        if self.arm.ik(&tool_down(target), &self.q).is_none() {
            return Err(self.unreachable(target, what));
        }
        let a = self.tcp();
        let horizontal = ((target[0] - a[0]).powi(2) + (target[1] - a[1]).powi(2)).sqrt();
        if horizontal > 0.005 {
            let top = self
                .aabbs(carried)
                .into_iter()
                .map(|(_, _, hi)| hi[2])
                .fold(0.0, f64::max);
            let zs = a[2].max(target[2]).max(top + hz + TRAVEL_CLEARANCE);
            if zs - a[2] > 1e-4 {
                self.line([a[0], a[1], zs], what, |_, _| ())?;
            }
            self.travel([target[0], target[1], zs], what)?;
        }
        self.line(target, what, |_, _| ())
    }

    /// The topmost object whose footprint (from its simulated position)
    /// contains (x, y), as the symbolic `pick` chooses.
    pub fn topmost_at(&self, x: f64, y: f64, openable_only: bool) -> Option<usize> {
        let world = self.world();
        let mut best: Option<(usize, f64)> = None;
        for (i, (o, s)) in self.program.objects.iter().zip(&world.objects).enumerate() {
            if s.held || (openable_only && !o.flags.contains("openable")) {
                continue;
            }
            let [px, py, pz] = s.position;
            if (x - px).abs() <= o.size[0] / 2.0 && (y - py).abs() <= o.size[1] / 2.0 {
                let top = pz + o.size[2] / 2.0;
                if best.is_none_or(|(_, t)| top > t) {
                    best = Some((i, top));
                }
            }
        }
        best.map(|(i, _)| i)
    }

    /// Attach object `o` to the hand where it is.
    pub fn attach(&mut self, o: usize) {
        let Some(obj) = self.objects.get(o) else {
            return;
        };
        let (Some(hand), Some(body)) =
            (self.pw.bodies.get(self.hand), self.pw.bodies.get(obj.body))
        else {
            return;
        };
        let rel = body.position().inv_mul(hand.position());
        let joint = FixedJointBuilder::new()
            .local_frame1(Pose::IDENTITY)
            .local_frame2(rel)
            .contacts_enabled(false);
        let body = obj.body;
        let handle = self.pw.impulse_joints.insert(self.hand, body, joint, true);
        self.carry = Some(Carry {
            object: ObjectId(o),
            joint: handle,
        });
    }

    /// Set object `o`'s pose to `at` (upright, at rest): what a declared
    /// primitive's effect puts there, which the arm does not realise.
    pub fn set_pose(&mut self, o: usize, at: [f64; 3]) {
        let Some(obj) = self.objects.get(o) else {
            return;
        };
        if let Some(b) = self.pw.bodies.get_mut(obj.body) {
            b.set_position(Pose::from_translation(v3(at)), true);
            b.set_linvel(Vector::ZERO, true);
            b.set_angvel(Vector::ZERO, true);
        }
    }

    /// Release the carried object.
    pub fn release(&mut self) {
        if let Some(c) = self.carry.take() {
            self.pw.impulse_joints.remove(c.joint, true);
        }
    }

    /// Slide object `o`'s lid open (away from the robot) or closed: first
    /// to the lid's handle (the centre of its top), then along x while the
    /// joint's motor follows the gripper. Something in the panel's way is an
    /// error.
    pub fn slide_lid(&mut self, o: usize, open: bool) -> Result<(), Box<SimError>> {
        let what = if open { "open" } else { "close" };
        let Some(lid) = self.objects.get(o).and_then(|s| s.lid) else {
            return Ok(());
        };
        let size = self.objects.get(o).map_or([0.0; 3], |s| s.size);
        let Some(lb) = self.pw.bodies.get(lid.body) else {
            return Ok(());
        };
        let lp = a3(lb.translation());
        let from = lp[0] - lid.x0;
        let to = if open { lid.travel } else { 0.0 };
        // The panel's swept volume must be free of other objects.
        let (x_lo, x_hi) = if open {
            (lid.x0 + size[0] / 2.0, lid.x0 + size[0] / 2.0 + lid.travel)
        } else {
            (lid.x0 - size[0] / 2.0, lid.x0 + size[0] / 2.0)
        };
        let (y_lo, y_hi) = (lp[1] - size[1] / 2.0, lp[1] + size[1] / 2.0);
        let (z_lo, z_hi) = (lp[2] - LID_THICKNESS / 2.0, lp[2] + LID_THICKNESS / 2.0);
        for (i, lo, hi) in self.aabbs(Some(o)) {
            if Some(i) == self.carry.map(|c| c.object.0) {
                continue;
            }
            if lo[0] < x_hi
                && hi[0] > x_lo
                && lo[1] < y_hi
                && hi[1] > y_lo
                && lo[2] < z_hi - 0.001
                && hi[2] > z_lo + 0.001
            {
                let fault = SimFault::NoRoomToOpen {
                    action: what,
                    object: self.name(o).to_string(),
                    blocker: self.name(i).to_string(),
                };
                return Err(SimError::new(self.step, self.span, fault));
            }
        }
        let handle = [lp[0], lp[1], lp[2] + LID_THICKNESS / 2.0];
        let tcp = self.tcp();
        if ((tcp[0] - handle[0]).powi(2) + (tcp[1] - handle[1]).powi(2)).sqrt() > 0.005 {
            self.moveto(handle)?;
        } else {
            self.line(handle, what, |_, _| ())?;
        }
        let end = [lid.x0 + to, handle[1], handle[2]];
        let joint = lid.joint;
        self.line(end, what, move |s, frac| {
            let target = from + (to - from) * frac;
            if let Some(j) = s.pw.impulse_joints.get_mut(joint, true) {
                j.data
                    .set_motor_position(JointAxis::LinX, target as f32, 2000.0, 100.0);
            }
        })?;
        self.dwell(self.opts.dwell)
    }

    /// Whether object `o`'s lid is shut (more than half-way closed).
    fn lid_closed(&self, o: &SimObject) -> Option<bool> {
        let lid = o.lid?;
        let b = self.pw.bodies.get(lid.body)?;
        Some(f64::from(b.translation().x) - lid.x0 < lid.travel / 2.0)
    }

    /// The world as the executor sees it, read from the simulated poses:
    /// every object's body centre, the drawer's state from its panel, the
    /// hand, the TCP.
    pub fn world(&self) -> World {
        let objects = self
            .objects
            .iter()
            .zip(&self.program.objects)
            .enumerate()
            .map(|(i, (s, o))| ObjectState {
                position: self
                    .pw
                    .bodies
                    .get(s.body)
                    .map_or(o.at.unwrap_or([0.0; 3]), |b| a3(b.translation())),
                closed: self.lid_closed(s).unwrap_or(o.closed),
                held: self.carry.is_some_and(|c| c.object.0 == i),
            })
            .collect();
        World {
            objects,
            ee: Some(self.tcp()),
            holding: self.carry.map(|c| c.object),
            // The discrete state has no body: the symbolic executor's.
            facts: self.facts.clone(),
        }
    }

    /// The tilt of object `o` from upright, radians.
    pub fn tilt(&self, o: usize) -> f64 {
        self.objects
            .get(o)
            .and_then(|s| self.pw.bodies.get(s.body))
            .map_or(0.0, |b| {
                let z = *b.rotation() * Vector::new(0.0, 0.0, 1.0);
                f64::from(z.z.clamp(-1.0, 1.0)).acos()
            })
    }
}

/// An object's body and colliders: a container with an interior is a floor
/// and four walls; an openable object also gets a top panel on a prismatic
/// joint (its drawer); a `cylinder` is a cylinder, a `hexagonalprism` and a
/// `triangularprism` their convex hulls, anything else (blocks, produce,
/// cans) a cuboid of its size. Objects without mass are fixed; containers that are
/// openable are fixed furniture.
fn build_object(pw: &mut PhysicsWorld, o: &Object) -> Result<SimObject, Box<SimError>> {
    let at = o.at.unwrap_or([0.0; 3]);
    let [sx, sy, sz] = o.size;
    if !(sx > 0.0 && sy > 0.0 && sz > 0.0) || o.size.iter().chain(&at).any(|v| !v.is_finite()) {
        let fault = SimFault::BadScene {
            object: o.name.clone(),
        };
        return Err(SimError::new(0, o.span, fault));
    }
    let openable = o.flags.contains("openable");
    // A kind flagged `fixed` (LongVIL's box has a fixed base) never moves.
    let fixed = o.mass <= 0.0 || openable || o.flags.contains("fixed");
    let builder = if fixed {
        RigidBodyBuilder::fixed()
    } else {
        RigidBodyBuilder::dynamic().can_sleep(false)
    };
    let body = pw.insert_body(builder.translation(v3(at)));
    let lid_t = if openable {
        LID_THICKNESS.min(sz / 4.0)
    } else {
        0.0
    };
    let colliders = part_colliders(pw, o, body, &parts(o, lid_t), fixed);
    let lid = openable.then(|| build_lid(pw, o, body, lid_t));
    Ok(SimObject {
        body,
        colliders,
        lid,
        size: o.size,
    })
}

/// The (half extents, centre offset) of each part of `o` below a lid
/// `lid_t` thick: a container with an interior is a floor and four walls,
/// anything else one box.
fn parts(o: &Object, lid_t: f64) -> Vec<([f64; 3], [f64; 3])> {
    let [sx, sy, sz] = o.size;
    let mut parts = Vec::new();
    let container = o.flags.contains("container");
    match o.interior {
        Some([ix, iy, iz]) if container && ix < sx && iy < sy && iz <= sz => {
            let (wx, wy, floor) = ((sx - ix) / 2.0, (sy - iy) / 2.0, (sz - iz).max(0.002));
            let wall_h = sz - floor - lid_t;
            let wall_z = -sz / 2.0 + floor + wall_h / 2.0;
            parts.push((
                [sx / 2.0, sy / 2.0, floor / 2.0],
                [0.0, 0.0, -sz / 2.0 + floor / 2.0],
            ));
            if wall_h > 0.0 {
                for s in [-1.0, 1.0] {
                    parts.push((
                        [wx / 2.0, sy / 2.0, wall_h / 2.0],
                        [s * (sx - wx) / 2.0, 0.0, wall_z],
                    ));
                    parts.push((
                        [ix / 2.0, wy / 2.0, wall_h / 2.0],
                        [0.0, s * (sy - wy) / 2.0, wall_z],
                    ));
                }
            }
        }
        _ => parts.push((
            [sx / 2.0, sy / 2.0, (sz - lid_t) / 2.0],
            [0.0, 0.0, -lid_t / 2.0],
        )),
    }
    parts
}

/// One collider per part on `body`, shaped by `o`'s kind, each with its
/// share of `o`'s mass by volume (a fixed body's colliders have none).
fn part_colliders(
    pw: &mut PhysicsWorld,
    o: &Object,
    body: RigidBodyHandle,
    parts: &[([f64; 3], [f64; 3])],
    fixed: bool,
) -> Vec<ColliderHandle> {
    let mass = o.mass.max(0.0);
    let volume: f64 = parts.iter().map(|(h, _)| 8.0 * h[0] * h[1] * h[2]).sum();
    let mut colliders = Vec::new();
    for (h, c) in parts {
        let part_mass = if volume > 0.0 {
            mass * 8.0 * h[0] * h[1] * h[2] / volume
        } else {
            0.0
        };
        let mut cb = part_shape(o, *h).translation(v3(*c)).friction(FRICTION);
        if !fixed {
            cb = cb.mass(part_mass.max(1e-3) as f32);
        }
        colliders.push(pw.insert_collider(cb, Some(body)));
    }
    colliders
}

/// The shape of a part of half extents `h`: a cylinder, the convex hull of
/// a hexagonal or triangular prism, as `o`'s kind says (a container's parts
/// are boxes), or a cuboid.
fn part_shape(o: &Object, h: [f64; 3]) -> ColliderBuilder {
    let container = o.flags.contains("container");
    let is = |k: &str| o.kinds.iter().any(|x| x == k) && !container;
    let cuboid = ColliderBuilder::cuboid(h[0] as f32, h[1] as f32, h[2] as f32);
    let (hx, hy, hz) = (h[0] as f32, h[1] as f32, h[2] as f32);
    if is("cylinder") {
        ColliderBuilder::cylinder(hz, hx.min(hy)).rotation(Vector::new(
            std::f32::consts::FRAC_PI_2,
            0.0,
            0.0,
        ))
    } else if is("hexagonalprism") {
        // A hexagon of circumradius half the x extent, flat faces up
        // and down.
        let r = hx.min(hy / (3f32.sqrt() / 2.0));
        let pts: Vec<Vector> = (0..6)
            .flat_map(|k| {
                let a = k as f32 * std::f32::consts::FRAC_PI_3;
                [-hz, hz].map(|z| Vector::new(r * a.cos(), r * a.sin(), z))
            })
            .collect();
        ColliderBuilder::convex_hull(&pts).unwrap_or(cuboid)
    } else if is("triangularprism") {
        // Resting on a face, its ridge along y on top.
        let pts: Vec<Vector> = [-hy, hy]
            .into_iter()
            .flat_map(|y| {
                [
                    Vector::new(-hx, y, -hz),
                    Vector::new(hx, y, -hz),
                    Vector::new(0.0, y, hz),
                ]
            })
            .collect();
        ColliderBuilder::convex_hull(&pts).unwrap_or(cuboid)
    } else {
        cuboid
    }
}

/// An openable object's top panel, `lid_t` thick, on a prismatic joint
/// along x to `body`: shut when the object is closed, slid off the
/// interior when it is open.
fn build_lid(pw: &mut PhysicsWorld, o: &Object, body: RigidBodyHandle, lid_t: f64) -> Lid {
    let at = o.at.unwrap_or([0.0; 3]);
    let [sx, sy, sz] = o.size;
    let mass = o.mass.max(0.0);
    let z = at[2] + sz / 2.0 - lid_t / 2.0;
    let lid_body = pw.insert_body(
        RigidBodyBuilder::dynamic()
            .can_sleep(false)
            .translation(v3([at[0], at[1], z])),
    );
    pw.insert_collider(
        ColliderBuilder::cuboid((sx / 2.0) as f32, (sy / 2.0) as f32, (lid_t / 2.0) as f32)
            // The panel touches nothing: its sweep is checked for room
            // before it moves, nothing may be placed on a drawer, and a
            // closed panel keeps the gripper out through the height of
            // the surface under it. (As a contact it would drag what
            // lies in the drawer along by friction.)
            .collision_groups(InteractionGroups::none())
            .friction(FRICTION)
            .mass((mass * 0.1).max(0.05) as f32),
        Some(lid_body),
    );
    let ix = o.interior.map_or(sx, |i| i[0].min(sx));
    let travel = (sx + ix) / 2.0;
    let start = if o.closed { 0.0 } else { travel };
    if !o.closed {
        if let Some(b) = pw.bodies.get_mut(lid_body) {
            b.set_translation(v3([at[0] + travel, at[1], z]), true);
        }
    }
    let joint = PrismaticJointBuilder::new(Vector::X)
        .local_anchor1(Vector::new(0.0, 0.0, (sz / 2.0 - lid_t / 2.0) as f32))
        .local_anchor2(Vector::ZERO)
        .limits([-0.001, travel as f32 + 0.001])
        .motor_position(start as f32, 2000.0, 100.0)
        .contacts_enabled(false);
    let jh = pw.impulse_joints.insert(body, lid_body, joint, true);
    Lid {
        body: lid_body,
        joint: jh,
        travel,
        x0: at[0],
    }
}

/// The TCP's path between two points: a straight line, or — when the line
/// would pass within [`AXIS_CLEARANCE`] of the base's axis — an arc round
/// it, radius and angle about the axis interpolated linearly (so the path
/// stays at least as far from the axis as its farther-in end).
struct Path {
    a: [f64; 3],
    b: [f64; 3],
    /// (radius, angle) of both ends about the base axis, when going round.
    polar: Option<([f64; 2], [f64; 2])>,
    /// The base's axis (x, y).
    base: [f64; 2],
}

impl Path {
    fn new(a: [f64; 3], b: [f64; 3], base: [f64; 2]) -> Path {
        let rel = |p: [f64; 3]| [p[0] - base[0], p[1] - base[1]];
        let (ra, rb) = (rel(a), rel(b));
        let d = [rb[0] - ra[0], rb[1] - ra[1]];
        let len2 = d[0] * d[0] + d[1] * d[1];
        // The point of the segment nearest the axis.
        let t = if len2 > 1e-12 {
            (-(ra[0] * d[0] + ra[1] * d[1]) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let near = (ra[0] + d[0] * t).hypot(ra[1] + d[1] * t);
        let radius = |p: [f64; 2]| p[0].hypot(p[1]);
        let polar =
            (near < AXIS_CLEARANCE && radius(ra).min(radius(rb)) > near + 1e-6 && len2 > 1e-6)
                .then(|| {
                    let (ta, mut tb) = (ra[1].atan2(ra[0]), rb[1].atan2(rb[0]));
                    let pi = std::f64::consts::PI;
                    while tb - ta > pi {
                        tb -= 2.0 * pi;
                    }
                    while tb - ta < -pi {
                        tb += 2.0 * pi;
                    }
                    ([radius(ra), ta], [radius(rb), tb])
                });
        Path { a, b, polar, base }
    }

    fn straight(a: [f64; 3], b: [f64; 3]) -> Path {
        Path {
            a,
            b,
            polar: None,
            base: [0.0; 2],
        }
    }

    fn at(&self, s: f64) -> [f64; 3] {
        let z = self.a[2] + (self.b[2] - self.a[2]) * s;
        match self.polar {
            None => [
                self.a[0] + (self.b[0] - self.a[0]) * s,
                self.a[1] + (self.b[1] - self.a[1]) * s,
                z,
            ],
            Some(([r0, t0], [r1, t1])) => {
                let (r, t) = (r0 + (r1 - r0) * s, t0 + (t1 - t0) * s);
                [self.base[0] + r * t.cos(), self.base[1] + r * t.sin(), z]
            }
        }
    }

    /// The length of the path (of the arc: summed over 64 chords).
    fn length(&self) -> f64 {
        let dist = |p: [f64; 3], q: [f64; 3]| {
            ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
        };
        match self.polar {
            None => dist(self.a, self.b),
            Some(_) => (1..=64)
                .map(|k| dist(self.at((k - 1) as f64 / 64.0), self.at(k as f64 / 64.0)))
                .sum(),
        }
    }
}

#[cfg(test)]
mod path_tests {
    use super::*;

    /// std::tabletop's base, at (0.15, 0).
    const BASE: f64 = 0.15;

    fn axis_distance(p: [f64; 3]) -> f64 {
        (p[0] - BASE).hypot(p[1])
    }

    #[test]
    fn a_line_far_from_the_base_stays_straight() {
        let p = Path::new([0.4, 0.3, 0.2], [0.7, -0.2, 0.2], [BASE, 0.0]);
        assert!(p.polar.is_none());
        let mid = p.at(0.5);
        assert!((mid[0] - 0.55).abs() < 1e-12 && (mid[1] - 0.05).abs() < 1e-12);
        assert!((p.length() - 0.3f64.hypot(0.5)).abs() < 1e-12);
    }

    #[test]
    fn a_line_across_the_base_goes_round_it() {
        // From in front of the base to behind it: the straight line passes
        // 0.05 m from the axis; the arc keeps at least the ends' radius.
        let (a, b) = ([0.45, 0.05, 0.3], [-0.15, -0.05, 0.3]);
        let p = Path::new(a, b, [BASE, 0.0]);
        assert!(p.polar.is_some());
        for k in 0..=100 {
            let x = p.at(k as f64 / 100.0);
            assert!(axis_distance(x) >= 0.29, "{x:?}");
            assert!((x[2] - 0.3).abs() < 1e-12);
        }
        let (s, e) = (p.at(0.0), p.at(1.0));
        for (q, r) in [(s, a), (e, b)] {
            assert!((q[0] - r[0]).abs() < 1e-9 && (q[1] - r[1]).abs() < 1e-9);
        }
        assert!(p.length() > 0.6);
        // A vertical line over a point near the axis is never an arc.
        assert!(Path::new([0.3, 0.0, 0.1], [0.3, 0.0, 0.4], [BASE, 0.0])
            .polar
            .is_none());
        assert!(Path::straight(a, b).polar.is_none());
    }
}
