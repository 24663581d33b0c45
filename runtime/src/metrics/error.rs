//! The error type shared by every metric in [`crate::metrics`].

use std::fmt;

/// Why a metric could not be computed from its input.
///
/// Every metric function validates its input first and reports the first problem it finds.
/// `input` names the argument (for example `"a"`, `"b"`, `"pred"`, `"truth"`, `"positions"`,
/// `"poses"` or `"actions"`) and `index` is the 0-based position of the offending element in
/// it, so that a caller can point at the bad pose or step.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum MetricError {
    /// The input has no elements.
    Empty {
        /// Which argument is empty.
        input: &'static str,
    },
    /// An element contains NaN or an infinity.
    NonFinite {
        /// Which argument holds the element.
        input: &'static str,
        /// The 0-based index of the element.
        index: usize,
    },
    /// A quaternion is exactly zero, so it does not describe a rotation (non-unit, non-zero
    /// quaternions are normalised instead).
    ZeroQuaternion {
        /// Which argument holds the quaternion.
        input: &'static str,
        /// The 0-based index of the pose.
        index: usize,
    },
    /// The predicted and true action lists have different lengths.
    LengthMismatch {
        /// Number of predicted steps.
        pred: usize,
        /// Number of true steps.
        truth: usize,
    },
    /// A vector has the wrong number of components.
    WrongDimension {
        /// Which argument holds the vector.
        input: &'static str,
        /// The 0-based index of the vector.
        index: usize,
        /// The accepted dimension(s), for the message.
        expected: &'static str,
        /// The dimension that was found.
        found: usize,
    },
    /// The input is shorter than the metric needs (for example TCP-VI needs T ≥ 3).
    TooShort {
        /// The metric that was asked for.
        metric: &'static str,
        /// The minimum number of samples it needs.
        required: usize,
        /// The number of samples given.
        found: usize,
    },
    /// A weight is negative, NaN or infinite.
    InvalidWeights {
        /// The translation weight that was given.
        w_t: f64,
        /// The rotation weight that was given.
        w_r: f64,
    },
    /// A resampling target of zero samples was requested.
    ZeroSampleCount,
    /// An interpolation parameter is NaN or infinite.
    NonFiniteParameter {
        /// The parameter's name.
        name: &'static str,
    },
    /// The JSON text could not be read. `index` is the element (pose or action vector) the
    /// problem is in, when it is known.
    Json {
        /// The 0-based element index, if the problem is inside one element.
        index: Option<usize>,
        /// The parser's message.
        message: String,
    },
}

impl fmt::Display for MetricError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Empty { input } => {
                write!(f, "`{input}` is empty; at least one element is needed")
            }
            Self::NonFinite { input, index } => {
                write!(
                    f,
                    "`{input}` element {index} contains NaN or an infinite value"
                )
            }
            Self::ZeroQuaternion { input, index } => write!(
                f,
                "`{input}` pose {index} has a zero quaternion, which is not a rotation"
            ),
            Self::LengthMismatch { pred, truth } => write!(
                f,
                "predicted and true actions differ in length ({pred} predicted, {truth} true)"
            ),
            Self::WrongDimension {
                input,
                index,
                expected,
                found,
            } => write!(
                f,
                "`{input}` element {index} has {found} components; expected {expected}"
            ),
            Self::TooShort {
                metric,
                required,
                found,
            } => write!(
                f,
                "{metric} needs at least {required} samples, but {found} were given"
            ),
            Self::InvalidWeights { w_t, w_r } => write!(
                f,
                "weights must be finite and non-negative (got w_t = {w_t}, w_r = {w_r})"
            ),
            Self::ZeroSampleCount => write!(f, "cannot resample to zero samples"),
            Self::NonFiniteParameter { name } => {
                write!(f, "parameter `{name}` is NaN or infinite")
            }
            Self::Json {
                index: Some(index),
                message,
            } => write!(f, "invalid JSON in element {index}: {message}"),
            Self::Json {
                index: None,
                message,
            } => write!(f, "invalid JSON: {message}"),
        }
    }
}

impl std::error::Error for MetricError {}
