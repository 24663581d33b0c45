//! Checks of the file's own scene and features that need no solver, and
//! `SceneStates`: the plan's ideal states in the file's scene, exactly
//! (what `spec` compares a demonstration with).

use super::*;

/// Checks of the file's own scene that need no solver: objects overlapping
/// at the start, objects outside the workspace, off the table, or (those
/// the plan uses) out of the arm's reach.
pub(super) fn scene_checks(ctx: &Ctx<'_>) -> Vec<SceneFinding> {
    let p = ctx.p;
    let mut found = Vec::new();
    let robot = p.env.robot.as_deref();
    // Objects the plan picks, places or places relative to.
    let touched: std::collections::BTreeSet<usize> = p
        .plan
        .iter()
        .flat_map(|s| s.args.iter())
        .filter_map(|a| match a {
            grasp_compiler::ir::Arg::Object(o) => Some(o.0),
            _ => None,
        })
        .collect();
    let object = |o: usize, at: [f64; 3]| ObjectAt {
        span: p.objects[o].span,
        name: p.objects[o].name.clone(),
        at,
    };
    for (a, oa) in p.objects.iter().enumerate() {
        let Some(pa) = oa.at else { continue };
        let (half, top) = (ctx.size[a][2] / 2.0, pa[2] + ctx.size[a][2] / 2.0);
        // Objects start on the table: `at` is the centre (z = half the
        // height), or the base of the model as LongVIL writes it (z = 0).
        let off_table = pa[2] < -1e-6 || pa[2] > half + TABLE_SLACK;
        if off_table {
            found.push(SceneFinding::NotOnTable {
                object: object(a, pa),
                kind: oa.kind.clone(),
                height: ctx.size[a][2],
            });
        }
        let grasp = [pa[0], pa[1], top.max(ctx.size[a][2])];
        if let Some(r) = robot.filter(|r| !off_table && touched.contains(&a) && !r.reaches(grasp)) {
            let distance = if r.from_base_axis(grasp) < r.inner_reach {
                GraspDistance::TooClose(r.from_base_axis(grasp))
            } else {
                GraspDistance::TooFar(r.from_shoulder(grasp))
            };
            found.push(SceneFinding::OutOfReach {
                object: object(a, pa),
                grasp: (grasp, distance),
                arm: reach_of(r),
            });
        }
        if let Some((lo, hi)) = p.workspace {
            if (0..2).any(|i| pa[i] < lo[i] || pa[i] > hi[i]) {
                found.push(SceneFinding::OutsideWorkspace {
                    object: object(a, pa),
                    workspace: (lo, hi),
                });
            }
        }
    }
    for (a, b) in overlaps(ctx) {
        let (Some(pa), Some(pb)) = (p.objects[a].at, p.objects[b].at) else {
            continue;
        };
        found.push(SceneFinding::Overlap {
            a: object(a, pa),
            b: object(b, pb),
        });
    }
    found
}

/// The pairs of objects whose boxes overlap at the start, each as (lower
/// index, higher), sorted: a sweep along x, so a scene of many objects
/// takes n log n, not n² (two boxes can only meet within the widest extent).
fn overlaps(ctx: &Ctx<'_>) -> Vec<(usize, usize)> {
    let p = ctx.p;
    let mut placed: Vec<(usize, [f64; 3])> = p
        .objects
        .iter()
        .enumerate()
        .filter_map(|(i, o)| o.at.map(|at| (i, at)))
        .collect();
    placed.sort_by(|u, v| u.1[0].total_cmp(&v.1[0]).then(u.0.cmp(&v.0)));
    let widest = ctx.size.iter().map(|s| s[0]).fold(0.0, f64::max);
    let mut pairs: Vec<(usize, usize)> = Vec::new();
    for (k, (a, pa)) in placed.iter().enumerate() {
        for (b, pb) in placed.iter().skip(k + 1) {
            if pb[0] - pa[0] >= widest {
                break;
            }
            let overlap = (0..3)
                .all(|i| (pa[i] - pb[i]).abs() < (ctx.size[*a][i] + ctx.size[*b][i]) / 2.0 - 1e-6);
            if overlap {
                pairs.push(((*a).min(*b), (*a).max(*b)));
            }
        }
    }
    pairs.sort_unstable();
    pairs
}

/// The arm's reach as the findings quote it.
fn reach_of(r: &grasp_compiler::resolve::RobotInfo) -> Reach {
    Reach {
        reach: r.reach,
        inner_reach: r.inner_reach,
        shoulder: r.shoulder_at(),
    }
}

/// Every point of every feature, where `follow` takes the camera over it
/// (at the follow height), lies in the workspace and in the arm's reach.
/// Both are convex (a box, a ball), so the points between two in-bounds
/// points are in bounds too: the corners of the polyline are all there is
/// to check, and its constants need no solver.
pub(super) fn feature_checks(p: &Program) -> Vec<SceneFinding> {
    let mut found = Vec::new();
    let robot = p.env.robot.as_deref();
    for f in &p.features {
        for (i, (pt, span)) in f.path.iter().zip(&f.point_spans).enumerate() {
            let w = [pt[0], pt[1], arm::FOLLOW_HEIGHT];
            let point = || PointAt {
                span: *span,
                feature: f.name.clone(),
                index: (i, f.path.len()),
                at: w,
            };
            if let Some((lo, hi)) = p.workspace {
                if (0..3).any(|k| w[k] < lo[k] || w[k] > hi[k]) {
                    found.push(SceneFinding::FeatureOutsideWorkspace {
                        point: point(),
                        workspace: (lo, hi),
                        follow_height: arm::FOLLOW_HEIGHT,
                    });
                }
            }
            let Some(r) = robot else { continue };
            if r.from_base_axis(w) < r.inner_reach {
                found.push(SceneFinding::FeatureTooClose {
                    point: point(),
                    from_axis: r.from_base_axis(w),
                    arm: reach_of(r),
                });
            } else if !r.reaches(w) {
                found.push(SceneFinding::FeatureOutOfReach {
                    point: point(),
                    from_shoulder: r.from_shoulder(w),
                    arm: reach_of(r),
                    follow_height: arm::FOLLOW_HEIGHT,
                });
            }
        }
    }
    found
}

/// The plan's own states in the file's own scene: the state before the
/// first step, then after each step, as the ideal execution of
/// [`verify_plan`] makes them, evaluated exactly at the scene's positions
/// (no solver). `grasp check --demo` compares them with what a
/// demonstration shows.
pub(crate) struct SceneStates<'p> {
    pub(super) ctx: Ctx<'p>,
    /// `states[k]`: after `k` steps.
    pub(super) states: Vec<World>,
    /// One evaluator for all questions, so that what the states share (an
    /// object's position after a step, the landing of a placement) is
    /// evaluated once, not once per fact asked about.
    pub(super) exact: std::cell::RefCell<Exact<'p>>,
    /// The same in floats, per slack.
    pub(super) shifted: std::cell::RefCell<Vec<(f64, Evaluator<'p>)>>,
    pub(super) scene: &'p Assignment,
    /// The step at which the ideal execution stopped, with the reason (a
    /// step the verifier does not model).
    pub(super) stopped: Option<(usize, String)>,
}

impl<'p> SceneStates<'p> {
    /// The program's own scene, for [`SceneStates::new`]: `None` when an
    /// object has no position.
    pub(crate) fn scene(p: &Program) -> Option<Assignment> {
        scene_assignment(p)
    }

    /// `None` when the program has no plan.
    pub(crate) fn new(p: &'p Program, scene: &'p Assignment) -> Option<SceneStates<'p>> {
        if p.plan.is_empty() || p.objects.is_empty() {
            return None;
        }
        let ctx = Ctx::new(p);
        // Terms as written (see `term::plain`): every comparison keeps its
        // operands, so that the 1 mm tolerance can shift it.
        let (states, stopped) = t::plain(|| {
            let mut states = vec![ctx.initial()];
            let mut stopped = None;
            for (k, step) in p.plan.iter().enumerate() {
                let Some(last) = states.last() else { break };
                match ctx.ideal(last, step) {
                    Ok(next) => states.push(next),
                    Err(e) => {
                        stopped = Some((k, e));
                        break;
                    }
                }
            }
            (states, stopped)
        });
        Some(SceneStates {
            ctx,
            states,
            exact: std::cell::RefCell::new(Exact::new(scene)),
            shifted: std::cell::RefCell::new(Vec::new()),
            scene,
            stopped,
        })
    }

    /// How many steps have a state after them.
    pub(crate) fn steps(&self) -> usize {
        self.states.len().saturating_sub(1)
    }

    /// The step (index into the plan) the execution stopped at, and why.
    pub(crate) fn stopped(&self) -> Option<&(usize, String)> {
        self.stopped.as_ref()
    }

    /// Whether `predicate(objects…)` (a predicate, relation or flag of the
    /// program's world) holds after `k` steps; `Err` says why it cannot be
    /// evaluated.
    pub(crate) fn holds(
        &self,
        k: usize,
        predicate: &str,
        objects: &[usize],
    ) -> Result<bool, String> {
        self.holds_with(k, predicate, objects, None)
    }

    /// [`Self::holds`] with every comparison of the formula shifted by
    /// `slack` metres in its favour (negative: against it), evaluated in
    /// floats: whether the fact holds within `slack` of its boundary. (The
    /// stdlib's relations compare only in positive positions.)
    pub(crate) fn holds_with(
        &self,
        k: usize,
        predicate: &str,
        objects: &[usize],
        slack: Option<f64>,
    ) -> Result<bool, String> {
        let w = self
            .states
            .get(k)
            .ok_or_else(|| format!("no state after {k} steps"))?;
        if objects.iter().any(|&o| o >= self.ctx.n()) {
            return Err("not an object of the scene".into());
        }
        let mut env = BTreeMap::new();
        let args: Vec<Expr> = objects
            .iter()
            .enumerate()
            .map(|(i, &o)| {
                let name = format!("#{i}");
                env.insert(name.clone(), Bound::Obj(o));
                Expr::Var(grasp_compiler::syntax::ast::Ident {
                    name,
                    span: Span::default(),
                })
            })
            .collect();
        let term = t::plain(|| self.ctx.enc_call_b(w, predicate, &args, &env, 0))?;
        Ok(match slack {
            // Exactly, in rationals, or in floats where they overflow (as
            // `holds_at`).
            None => self
                .exact
                .borrow_mut()
                .bool(&term)
                .unwrap_or_else(|| Evaluator::new(self.scene, 0.0).bool(&term)),
            // Every comparison shifted by `slack` (in floats).
            Some(tol) => {
                let mut shifted = self.shifted.borrow_mut();
                let i = match shifted.iter().position(|(t, _)| *t == tol) {
                    Some(i) => i,
                    None => {
                        shifted.push((tol, Evaluator::new(self.scene, tol)));
                        shifted.len() - 1
                    }
                };
                match shifted.get_mut(i) {
                    Some((_, ev)) => ev.bool(&term),
                    None => Evaluator::new(self.scene, tol).bool(&term),
                }
            }
        })
    }
}

impl Walk<'_, '_> {
    /// Occupied targets in the file's own scene: where the code's release
    /// lands on an object the plan's relation does not name (not where the
    /// target is taken in every configuration: that was said already).
    pub(super) fn occupied_in_scene(&self, report: &mut PlanReport) {
        let (ctx, p) = (self.ctx, self.p);
        let Some(scene) = self.scene else {
            return;
        };
        for (k, landings) in &self.landings_by_step {
            if self.never_free.contains(k) {
                continue;
            }
            let step = &p.plan[*k];
            let reference = step.object(2).map(|o| o.0);
            let rel = step
                .relation()
                .and_then(|r| p.env.relation_key(r))
                .unwrap_or("");
            for (_, landed) in landings {
                for (o, cond) in landed.iter().enumerate() {
                    if !holds_at(scene, cond) {
                        continue;
                    }
                    let expected = match rel {
                        "on_top_of" => reference == Some(o),
                        "into" => {
                            reference == Some(o)
                                || reference.is_some_and(|r| {
                                    ctx.relation(&self.states[*k], "into", o, r, 0)
                                        .is_ok_and(|b| holds_at(scene, &b))
                                })
                        }
                        _ => false,
                    };
                    if !expected {
                        let what = step
                            .object(0)
                            .map(|h| ctx.name(h.0).to_string())
                            .unwrap_or_else(|| "the object".into());
                        let finding = SceneFinding::OccupiedTarget {
                            step: StepAt::of(step),
                            placed: what,
                            on: (p.objects[o].span, ctx.name(o).to_string()),
                        };
                        report.diagnostics.push(finding.diagnostic());
                    }
                }
            }
        }
    }
}
