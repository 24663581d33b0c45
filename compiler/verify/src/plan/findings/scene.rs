//! What the checks of the file's own scene find: E04xx that need no
//! solver, and W0401, a target the file's scene shows taken.

use grasp_compiler::codes::Code;
use grasp_compiler::diagnostic::Diagnostic;
use grasp_compiler::source::Span;

use super::StepAt;

/// An object of the scene as a finding names it.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectAt {
    /// The object's declaration.
    pub span: Span,
    /// Its name.
    pub name: String,
    /// Where the scene puts it (`at`).
    pub at: [f64; 3],
}

/// A point of a feature (`follow`'s path) as a finding names it.
#[derive(Debug, Clone, PartialEq)]
pub struct PointAt {
    /// The point in the feature's declaration.
    pub span: Span,
    /// The feature's name.
    pub feature: String,
    /// The point's index on the path, and how many points the path has.
    pub index: (usize, usize),
    /// Where `follow` takes the camera over it.
    pub at: [f64; 3],
}

/// The arm's reach as the findings quote it (`resolve::Robot`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reach {
    /// How far from its shoulder it reaches, pointing down.
    pub reach: f64,
    /// How near to its base's axis it reaches at the least.
    pub inner_reach: f64,
    /// Where its shoulder is.
    pub shoulder: [f64; 3],
}

/// The workspace's box, corners low and high.
pub type Workspace = ([f64; 3], [f64; 3]);

/// What the checks of a scene find.
#[derive(Debug, Clone, PartialEq)]
pub enum SceneFinding {
    /// E0405: an object that starts below the table or above it.
    NotOnTable {
        /// The object.
        object: ObjectAt,
        /// Its kind.
        kind: String,
        /// Its height.
        height: f64,
    },
    /// E0404: an object the plan uses that the arm cannot reach.
    OutOfReach {
        /// The object.
        object: ObjectAt,
        /// The point the arm would grasp it at.
        grasp: ([f64; 3], GraspDistance),
        /// The arm's reach.
        arm: Reach,
    },
    /// E0403: an object that starts outside the workspace.
    OutsideWorkspace {
        /// The object.
        object: ObjectAt,
        /// The workspace.
        workspace: Workspace,
    },
    /// E0402: two objects whose boxes intersect at the start.
    Overlap {
        /// The first object (by declaration order).
        a: ObjectAt,
        /// The second, where the finding points.
        b: ObjectAt,
    },
    /// W0401: a placement whose target is taken in the file's own scene:
    /// the placed object lands on another.
    OccupiedTarget {
        /// The step.
        step: StepAt,
        /// The placed object's name (or "the object").
        placed: String,
        /// The object it lands on.
        on: (Span, String),
    },
    /// E0403: a point of a feature outside the workspace.
    FeatureOutsideWorkspace {
        /// The point.
        point: PointAt,
        /// The workspace.
        workspace: Workspace,
        /// The height `follow` moves at.
        follow_height: f64,
    },
    /// E0404: a point of a feature too close to the robot's base.
    FeatureTooClose {
        /// The point.
        point: PointAt,
        /// Its distance from the base's axis.
        from_axis: f64,
        /// The arm's reach.
        arm: Reach,
    },
    /// E0404: a point of a feature out of the arm's reach.
    FeatureOutOfReach {
        /// The point.
        point: PointAt,
        /// Its distance from the shoulder.
        from_shoulder: f64,
        /// The arm's reach.
        arm: Reach,
        /// The height `follow` moves at.
        follow_height: f64,
    },
}

/// How far a grasp point is from where the arm reaches: too close to its
/// base's axis (the distance from it), or beyond its reach (the distance
/// from its shoulder).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GraspDistance {
    /// Closer to the base's axis than the arm reaches.
    TooClose(f64),
    /// Farther from the shoulder than the arm reaches.
    TooFar(f64),
}

impl SceneFinding {
    /// The finding's code.
    pub fn code(&self) -> Code {
        match self {
            SceneFinding::NotOnTable { .. } => Code::NotOnTable,
            SceneFinding::OutOfReach { .. }
            | SceneFinding::FeatureTooClose { .. }
            | SceneFinding::FeatureOutOfReach { .. } => Code::OutOfReach,
            SceneFinding::OutsideWorkspace { .. }
            | SceneFinding::FeatureOutsideWorkspace { .. } => Code::OutsideWorkspace,
            SceneFinding::Overlap { .. } => Code::Overlap,
            SceneFinding::OccupiedTarget { .. } => Code::OccupiedTarget,
        }
    }

    /// The finding in words: one arm per finding, the scene checks' words
    /// in one place (long as a table is, not as logic).
    pub fn diagnostic(self) -> Diagnostic {
        let code = self.code();
        match self {
            SceneFinding::NotOnTable { object, kind, height } => {
                let z = object.at[2];
                Diagnostic::new(
                    code,
                    object.span,
                    if z < 0.0 {
                        format!("`{}` starts below the table", object.name)
                    } else {
                        format!("`{}` does not stand on the table", object.name)
                    },
                )
                .with_label(format!("at z = {z:.3}"))
                .with_help(format!(
                    "objects start on the table (z = 0 is its top): `at` is the centre of the box, z = {:.3} for this {kind} ({height:.3} m high)",
                    height / 2.0
                ))
            }
            SceneFinding::OutOfReach {
                object,
                grasp: (_, distance),
                arm,
            } => {
                let near = matches!(distance, GraspDistance::TooClose(_));
                Diagnostic::new(
                    code,
                    object.span,
                    format!(
                        "`{}` is {} the arm's reach",
                        object.name,
                        if near { "too close to the base for" } else { "out of" }
                    ),
                )
                .with_label(match distance {
                    GraspDistance::TooClose(d) => format!(
                        "{d:.3} m from the base's axis, {:.2} m at least",
                        arm.inner_reach
                    ),
                    GraspDistance::TooFar(d) => {
                        format!("{d:.3} m from the shoulder, {:.2} m at most", arm.reach)
                    }
                })
                .with_help(format!(
                    "the plan uses `{}`; with the gripper pointing down the arm reaches {:.2} m from its shoulder at ({:.2}, {:.2}, {:.4}) and no nearer than {:.2} m to its base's axis",
                    object.name,
                    arm.reach,
                    arm.shoulder[0],
                    arm.shoulder[1],
                    arm.shoulder[2],
                    arm.inner_reach
                ))
            }
            SceneFinding::OutsideWorkspace {
                object,
                workspace: (lo, hi),
            } => Diagnostic::new(
                code,
                object.span,
                format!("`{}` lies outside the workspace", object.name),
            )
            .with_label(format!("at ({:.3}, {:.3})", object.at[0], object.at[1]))
            .with_help(format!(
                "the workspace spans x {:.3} to {:.3} and y {:.3} to {:.3}",
                lo[0], hi[0], lo[1], hi[1]
            )),
            SceneFinding::Overlap { a, b } => Diagnostic::new(
                code,
                b.span,
                format!("`{}` and `{}` overlap in the scene", a.name, b.name),
            )
            .with_label(format!("at ({:.3}, {:.3}, {:.3})", b.at[0], b.at[1], b.at[2]))
            .with_secondary(
                a.span,
                format!("at ({:.3}, {:.3}, {:.3})", a.at[0], a.at[1], a.at[2]),
            )
            .with_help("their boxes (centre `at`, extents `size`) intersect; move one of them"),
            SceneFinding::OccupiedTarget {
                step,
                placed,
                on: (stands, on),
            } => Diagnostic::new(
                code,
                step.span,
                format!("step {}: `{placed}` lands on top of `{on}`", step.number),
            )
            .with_label(format!("the spot is taken by `{on}` in this scene"))
            .with_secondary(stands, "it stands here")
            .with_help(format!(
                "`place()` releases onto the highest surface under the gripper, so `{placed}` ends up stacked on `{on}`; if the plan meant free table space, move `{on}` first or choose another spot"
            ))
            .at_step(step.number),
            SceneFinding::FeatureOutsideWorkspace {
                point,
                workspace: (lo, hi),
                follow_height,
            } => {
                let w = point.at;
                Diagnostic::new(
                    code,
                    point.span,
                    format!(
                        "{} feature `{}` lies outside the workspace",
                        which(point.index),
                        point.feature
                    ),
                )
                .with_label(format!(
                    "`follow` takes the camera to ({:.3}, {:.3}, {:.3})",
                    w[0], w[1], w[2]
                ))
                .with_help(format!(
                    "the workspace spans x {:.3} to {:.3}, y {:.3} to {:.3} and z {:.3} to {:.3}; `follow` moves {follow_height:.1} m above the table",
                    lo[0], hi[0], lo[1], hi[1], lo[2], hi[2]
                ))
            }
            SceneFinding::FeatureTooClose {
                point,
                from_axis,
                arm,
            } => Diagnostic::new(
                code,
                point.span,
                format!(
                    "{} feature `{}` is too close to the robot's base",
                    which(point.index),
                    point.feature
                ),
            )
            .with_label(format!(
                "{from_axis:.3} m from the base's axis, {:.2} m at least",
                arm.inner_reach
            ))
            .with_help("with the camera pointing down the arm cannot fold back over its own base; move the feature away from the robot"),
            SceneFinding::FeatureOutOfReach {
                point,
                from_shoulder,
                arm,
                follow_height,
            } => Diagnostic::new(
                code,
                point.span,
                format!(
                    "{} feature `{}` is out of the arm's reach",
                    which(point.index),
                    point.feature
                ),
            )
            .with_label(format!(
                "{from_shoulder:.3} m from the shoulder, {:.3} m at most",
                arm.reach
            ))
            .with_help(format!(
                "with the camera pointing down at {follow_height:.1} m the arm reaches {:.2} m from its shoulder at ({:.2}, {:.2}, {:.4}); bring the feature closer to the robot",
                arm.reach,
                arm.shoulder[0],
                arm.shoulder[1],
                arm.shoulder[2]
            )),
        }
    }
}

/// "the start of", "point 3 of", "the end of" a feature's path.
fn which((i, n): (usize, usize)) -> String {
    match i {
        0 => "the start of".to_string(),
        i if i + 1 == n => "the end of".to_string(),
        i => format!("point {} of", i + 1),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use grasp_compiler::source::FileId;

    #[test]
    fn a_feature_point_is_named_by_its_place_on_the_path() {
        assert_eq!(which((0, 3)), "the start of");
        assert_eq!(which((1, 3)), "point 2 of");
        assert_eq!(which((2, 3)), "the end of");
    }

    #[test]
    fn an_object_out_of_reach_says_which_way() {
        let object = ObjectAt {
            span: Span::point(FileId(0), 0),
            name: "cup".into(),
            at: [0.0, 0.0, 0.05],
        };
        let arm = Reach {
            reach: 0.85,
            inner_reach: 0.2,
            shoulder: [0.15, 0.0, 0.1625],
        };
        for (distance, message, label) in [
            (
                GraspDistance::TooClose(0.1),
                "`cup` is too close to the base for the arm's reach",
                "0.100 m from the base's axis, 0.20 m at least",
            ),
            (
                GraspDistance::TooFar(0.9),
                "`cup` is out of the arm's reach",
                "0.900 m from the shoulder, 0.85 m at most",
            ),
        ] {
            let d = SceneFinding::OutOfReach {
                object: object.clone(),
                grasp: ([0.0, 0.0, 0.1], distance),
                arm,
            }
            .diagnostic();
            assert_eq!(d.code, Code::OutOfReach);
            assert_eq!(d.message, message);
            assert_eq!(d.primary_label.as_deref(), Some(label));
        }
    }
}
