//! `grasp eval`: score a policy's output against a reference with the metrics of
//! `grasp_runtime::metrics` — D_DTW and the TCP smoothness figures for pose
//! trajectories, the action similarity for action vectors.
//!
//! Exit codes: 0 when the figures were computed, 1 when a file's content is
//! malformed (the message names the file and the element), 2 when a file is
//! missing or unreadable or an option is invalid.

use grasp_runtime::metrics::{
    action_similarity, d_dtw_windowed, parse_action_vectors, tcp_pi, tcp_vi, MetricError,
    Trajectory, Weights,
};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Inputs larger than this are refused before reading.
const MAX_INPUT: u64 = 256 << 20;

#[derive(clap::Subcommand, Debug)]
#[command(defer = true)]
pub enum EvalCommand {
    /// Score a predicted demonstration against a reference: action accuracy and state
    /// recall (Video2Demo).
    ///
    /// Timesteps are matched by position. Facts match when their predicates and
    /// arguments are equal after normalisation (case, spacing, quotes), or equivalent
    /// by the vocabulary's axioms: converse relations (`is_left_of(a, b)` ≡
    /// `is_right_of(b, a)`) and synonyms. Action accuracy: the share of reference
    /// actions the prediction matches. State recall: the share of reference facts the
    /// prediction states too (recall, not precision, as in the paper). Inputs: grasp
    /// `demo` blocks, Video2Demo JSON or Demo2Code traces.
    Demos {
        #[arg(long, value_name = "FILE")]
        pred: PathBuf,
        #[arg(long = "ref", value_name = "FILE")]
        reference: PathBuf,
        /// `json`: {"timesteps", "action_accuracy", "state_recall", "per_step"}.
        #[arg(long, value_enum, default_value_t = Format::Human)]
        format: Format,
        /// Per timestep, whether the action matches and which facts were missed.
        #[arg(long)]
        explain: bool,
    },
    /// Score predicted programs against reference tasks: EMA, FSA and SMS (LongVIL).
    ///
    /// EMA: the code lines are equal in canonical form (LongVIL-compatible; spacing,
    /// quotes and comments do not count, variable names do); EMA-IR: the lowered core
    /// IR is equal (variable names do not count either). FSA: both programs run in the
    /// symbolic executor from the reference's initial positions and end in the same
    /// state (held object, open/closed, stacking and containment, positions within
    /// 1 cm); a prediction that does not import or resolve (E01xx, E02xx) has FSA 0.
    /// SMS-steps (`sms_steps`): the matching prefix of plan steps over the
    /// reference's length — not LongVIL's SMS, which counts code lines (see --compat).
    /// Rows per level (LongVIL's `level`, else 1–4 / 5–8 / 9–18 actions) and in total.
    ///
    /// --pred and --ref are two files (one task) or two directories of `.json` files
    /// (matched by `id`, else by the reference's file name appearing in the
    /// prediction's path). Predictions may be LongVIL task files or LongVIL
    /// predictions (plans in English, code per step).
    Programs {
        /// The predicted program(s): a file or a directory.
        #[arg(long, value_name = "PATH")]
        pred: PathBuf,
        /// The reference task(s): a file or a directory.
        #[arg(long = "ref", value_name = "PATH")]
        reference: PathBuf,
        /// `json`: {"n", "ema", "ema_ir", "fsa", "sms_steps", "levels": {…}}, and
        /// with `--compat longvil` also "longvil": {"n", "ema", "sms", "fsa",
        /// "dropped", "unreproduced"} at the top and in each level.
        #[arg(long, value_enum, default_value_t = Format::Human)]
        format: Format,
        /// Per task, print the first deviating step (both versions) and why the
        /// final states differ; with `--compat longvil`, also where LongVIL's
        /// figures differ from grasp's and why, and why a pair was dropped.
        #[arg(long)]
        explain: bool,
        /// Also score every pair exactly as LongVIL's own `evaluate.py` does (its
        /// normalised code lines for EMA, matching code lines for SMS, its 0.1 m
        /// grid executor for FSA) in a second table. Pairs it raises on (unknown
        /// object, empty hand, closed drawer, unparsable getpos, …) or never
        /// finishes are dropped from its means, as its batch mode does, and named.
        #[arg(long, value_enum, value_name = "DEFINITION")]
        compat: Option<Compat>,
    },
    /// Compare a predicted pose trajectory with a reference: D_DTW, TCP-PI and TCP-VI.
    ///
    /// D_DTW = sqrt(DTW/m), the dynamic-time-warping distance of the VLA
    /// feature-following inspection paper. Each cell of the DTW grid costs
    /// (w_t‖Δp‖ + w_r·θ)², where ‖Δp‖ is the distance of the two positions (metres)
    /// and θ the SO(3) geodesic angle between the two orientations (radians; q and −q
    /// are the same rotation); the steps are (i−1, j), (i, j−1) and (i−1, j−1), and
    /// DTW is the accumulated cost of the best path. The longer trajectory is first
    /// resampled to the shorter's length m, uniformly in sample index (lerp for
    /// positions, slerp for quaternions); the time stamps `t` are not used. The result
    /// does not depend on which file is --pred and which is --ref.
    ///
    /// TCP-PI (position instability) is the mean absolute first difference of the
    /// positions, taken per axis and averaged over x, y and z: the formula of Valle et
    /// al. 2025's code (`compute_TCP_position_instability`). TCP-VI (velocity
    /// instability) is the mean absolute second difference, halved, averaged over the
    /// axes. The inspection paper describes TCP-PI as "based on second-order
    /// differences", which is TCP-VI in the original code — both are reported, for
    /// each trajectory. TCP-PI needs at least 2 poses and TCP-VI at least 3 (null
    /// otherwise). Lower is steadier.
    ///
    /// File format: {"poses": [{"t": s, "position": [x, y, z], "quaternion": [x, y, z,
    /// w]}, …]} (quaternions in scipy order, normalised when read).
    ///
    /// Exit codes: 0 ok; 1 malformed content (the message names the file and the
    /// pose); 2 missing or unreadable file, or an invalid option.
    Trajectory {
        /// The predicted trajectory (JSON).
        #[arg(long, value_name = "FILE")]
        pred: PathBuf,
        /// The reference trajectory (JSON).
        #[arg(long = "ref", value_name = "FILE")]
        reference: PathBuf,
        /// Weight w_t of the position distance ‖Δp‖ (per metre).
        #[arg(long, default_value_t = Weights::PAPER.w_t, value_parser = parse_weight, allow_negative_numbers = true)]
        w_t: f64,
        /// Weight w_r of the geodesic angle θ (per radian).
        #[arg(long, default_value_t = Weights::PAPER.w_r, value_parser = parse_weight, allow_negative_numbers = true)]
        w_r: f64,
        /// Restrict the warping path to a Sakoe–Chiba band of N samples around the
        /// diagonal (|i − j| ≤ N on the m × m grid); 0 is the diagonal only. By default
        /// the full grid, as in the paper, for up to 10 000 samples (more need a band).
        #[arg(long, value_name = "N")]
        window: Option<usize>,
        /// `human`: a table with a line on each figure; `json`: one object
        /// {"d_dtw", "m", "tcp_pi_pred", "tcp_pi_ref", "tcp_vi_pred", "tcp_vi_ref"}.
        #[arg(long, value_enum, default_value_t = Format::Human)]
        format: Format,
    },
    /// Compare predicted action vectors with reference ones: the action similarity S̄.
    ///
    /// Each file is a JSON list of actions [tx, ty, tz, γx, γy, γz] (translation,
    /// rotation), or 7-D with a gripper component, which is ignored. Both lists must
    /// have the same length. For each step, s_i = 1 − θ_i/π, with θ_i the angle between
    /// the weighted vectors [w_t·t ; w_r·γ] of the prediction and the reference (1 for
    /// the same direction or both zero, 0.5 orthogonal, 0 opposite or exactly one
    /// zero); the similarity is the mean of the s_i.
    ///
    /// Exit codes: 0 ok; 1 malformed content (the message names the file and the
    /// step) or lists of different lengths; 2 missing or unreadable file, or an
    /// invalid option.
    Actions {
        /// The predicted actions (JSON).
        #[arg(long, value_name = "FILE")]
        pred: PathBuf,
        /// The reference actions (JSON).
        #[arg(long = "ref", value_name = "FILE")]
        reference: PathBuf,
        /// Weight w_t of the translation part.
        #[arg(long, default_value_t = Weights::PAPER.w_t, value_parser = parse_weight, allow_negative_numbers = true)]
        w_t: f64,
        /// Weight w_r of the rotation part.
        #[arg(long, default_value_t = Weights::PAPER.w_r, value_parser = parse_weight, allow_negative_numbers = true)]
        w_r: f64,
        /// `human`: the mean and the per-step values; `json`: one object
        /// {"similarity", "per_step"}.
        #[arg(long, value_enum, default_value_t = Format::Human)]
        format: Format,
    },
}

/// Another evaluator's definitions, reproduced beside grasp's.
#[derive(Clone, Copy, Debug, clap::ValueEnum, PartialEq, Eq)]
pub enum Compat {
    /// LongVIL's `evaluate.py` (`evaluate_pair`), quirks included.
    Longvil,
}

#[derive(Clone, Copy, Debug, clap::ValueEnum, PartialEq, Eq)]
pub enum Format {
    Human,
    Json,
}

/// A weight: a finite, non-negative number.
fn parse_weight(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(w) if w.is_finite() && w >= 0.0 => Ok(w),
        Ok(_) => Err("a weight must be finite and non-negative".into()),
        Err(e) => Err(format!("not a number: {e}")),
    }
}

pub fn run(cmd: EvalCommand) -> ExitCode {
    let result = match cmd {
        EvalCommand::Demos {
            pred,
            reference,
            format,
            explain,
        } => return crate::eval_demos::run(&pred, &reference, format == Format::Json, explain),
        EvalCommand::Programs {
            pred,
            reference,
            format,
            explain,
            compat,
        } => {
            return crate::eval_programs::run(
                &pred,
                &reference,
                format == Format::Json,
                explain,
                compat == Some(Compat::Longvil),
            )
        }
        EvalCommand::Trajectory {
            pred,
            reference,
            w_t,
            w_r,
            window,
            format,
        } => trajectory(&pred, &reference, Weights::new(w_t, w_r), window, format),
        EvalCommand::Actions {
            pred,
            reference,
            w_t,
            w_r,
            format,
        } => actions(&pred, &reference, Weights::new(w_t, w_r), format),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(failure) => {
            for m in &failure.messages {
                errln!("error: {m}");
            }
            ExitCode::from(failure.code)
        }
    }
}

/// Why `eval` stopped: the messages to print and the exit code.
struct Failure {
    code: u8,
    messages: Vec<String>,
}

impl Failure {
    fn content(message: String) -> Self {
        Self {
            code: 1,
            messages: vec![message],
        }
    }
}

/// Reads a file as text. `Err((2, …))` for I/O problems, `Err((1, …))` for text that is
/// not UTF-8.
fn read_text(path: &Path) -> Result<String, (u8, String)> {
    let name = path.display();
    let meta = std::fs::metadata(path).map_err(|e| (2, format!("cannot read `{name}`: {e}")))?;
    if meta.is_dir() {
        return Err((2, format!("cannot read `{name}`: it is a directory")));
    }
    if meta.len() > MAX_INPUT {
        return Err((
            2,
            format!(
                "`{name}` is {} bytes; inputs larger than {MAX_INPUT} bytes are refused",
                meta.len()
            ),
        ));
    }
    let bytes = std::fs::read(path).map_err(|e| (2, format!("cannot read `{name}`: {e}")))?;
    String::from_utf8(bytes).map_err(|e| {
        (
            1,
            format!(
                "`{name}`: not UTF-8 text (invalid byte at offset {})",
                e.utf8_error().valid_up_to()
            ),
        )
    })
}

/// Reads both files, then parses both, reporting every problem found at that stage:
/// I/O problems first (exit 2), else content problems (exit 1).
fn load_pair<T>(
    pred: &Path,
    reference: &Path,
    parse: impl Fn(&str) -> Result<T, MetricError>,
) -> Result<(T, T), Failure> {
    let texts = [read_text(pred), read_text(reference)];
    let io: Vec<String> = texts
        .iter()
        .filter_map(|t| match t {
            Err((2, m)) => Some(m.clone()),
            _ => None,
        })
        .collect();
    if !io.is_empty() {
        return Err(Failure {
            code: 2,
            messages: io,
        });
    }
    let mut messages = Vec::new();
    let mut parsed = Vec::with_capacity(2);
    for (path, text) in [pred, reference].into_iter().zip(texts) {
        match text {
            Ok(text) => match parse(&text) {
                Ok(v) => parsed.push(v),
                Err(e) => messages.push(format!("`{}`: {e}", path.display())),
            },
            Err((_, m)) => messages.push(m),
        }
    }
    let mut parsed = parsed.into_iter();
    match (messages.is_empty(), parsed.next(), parsed.next()) {
        (true, Some(a), Some(b)) => Ok((a, b)),
        _ => Err(Failure { code: 1, messages }),
    }
}

/// A metric that is undefined for short input: `None` for [`MetricError::TooShort`].
fn optional(r: Result<f64, MetricError>, path: &Path) -> Result<Option<f64>, Failure> {
    match r {
        Ok(v) => Ok(Some(v)),
        Err(MetricError::TooShort { .. }) => Ok(None),
        Err(e) => Err(Failure::content(format!("`{}`: {e}", path.display()))),
    }
}

/// The most samples `eval trajectory` compares over the full DTW grid
/// (m² cells; 10⁸ take about a second). Longer trajectories need
/// `--window`, which makes the work m × (2N + 1).
const MAX_FULL_GRID: usize = 10_000;

/// The JSON output of `eval trajectory`, in this key order.
#[derive(Serialize)]
struct TrajectoryScores {
    d_dtw: f64,
    m: usize,
    tcp_pi_pred: Option<f64>,
    tcp_pi_ref: Option<f64>,
    tcp_vi_pred: Option<f64>,
    tcp_vi_ref: Option<f64>,
}

fn trajectory(
    pred_path: &Path,
    ref_path: &Path,
    weights: Weights,
    window: Option<usize>,
    format: Format,
) -> Result<(), Failure> {
    let (pred, reference) = load_pair(pred_path, ref_path, Trajectory::from_json_str)?;
    let m = pred.poses.len().min(reference.poses.len());
    if window.is_none() && m > MAX_FULL_GRID {
        return Err(Failure::content(format!(
            "`{}` and `{}` have {} and {} poses: D_DTW over the full grid would compare {m} × {m} samples; \
             without `--window` grasp compares at most {MAX_FULL_GRID} samples. Pass `--window N` \
             (a Sakoe–Chiba band, e.g. `--window {}`; the work is m × (2N + 1))",
            pred_path.display(),
            ref_path.display(),
            pred.poses.len(),
            reference.poses.len(),
            (m / 20).max(1),
        )));
    }
    let dtw =
        d_dtw_windowed(&pred.to_poses(), &reference.to_poses(), weights, window).map_err(|e| {
            let name = match &e {
                MetricError::NonFinite { input: "b", .. }
                | MetricError::ZeroQuaternion { input: "b", .. }
                | MetricError::Empty { input: "b" } => ref_path,
                _ => pred_path,
            };
            Failure::content(format!("`{}`: D_DTW: {e}", name.display()))
        })?;
    let (pp, rp) = (pred.positions(), reference.positions());
    let scores = TrajectoryScores {
        d_dtw: dtw.d,
        m: dtw.m,
        tcp_pi_pred: optional(tcp_pi(&pp), pred_path)?,
        tcp_pi_ref: optional(tcp_pi(&rp), ref_path)?,
        tcp_vi_pred: optional(tcp_vi(&pp), pred_path)?,
        tcp_vi_ref: optional(tcp_vi(&rp), ref_path)?,
    };
    match format {
        Format::Json => outln!("{}", to_json(&scores)),
        Format::Human => print_trajectory_scores(
            &scores,
            (pred_path, pp.len()),
            (ref_path, rp.len()),
            weights,
            window,
        ),
    }
    Ok(())
}

/// The trajectory scores as a table, with what each figure means; `pred`
/// and `reference` are the files with their numbers of poses.
fn print_trajectory_scores(
    scores: &TrajectoryScores,
    pred: (&Path, usize),
    reference: (&Path, usize),
    weights: Weights,
    window: Option<usize>,
) {
    let opt = |v: Option<f64>| v.map_or_else(|| "n/a".to_string(), num);
    let band = window.map_or_else(
        || "the full grid".to_string(),
        |w| format!("a band of {w} around the diagonal"),
    );
    outln!("pred: {} ({} poses)", pred.0.display(), pred.1);
    outln!("ref:  {} ({} poses)", reference.0.display(), reference.1);
    outln!();
    outln!("{:<12} {}", "figure", "value");
    outln!("{:<12} {}", "D_DTW", num(scores.d_dtw));
    outln!("{:<12} {}", "m", scores.m);
    outln!("{:<12} {}", "TCP-PI pred", opt(scores.tcp_pi_pred));
    outln!("{:<12} {}", "TCP-PI ref", opt(scores.tcp_pi_ref));
    outln!("{:<12} {}", "TCP-VI pred", opt(scores.tcp_vi_pred));
    outln!("{:<12} {}", "TCP-VI ref", opt(scores.tcp_vi_ref));
    outln!();
    outln!(
        "D_DTW   sqrt(DTW/m), DTW over the cost (w_t·‖Δp‖ + w_r·θ)² with θ the SO(3) geodesic\n        \
         angle (w_t = {}, w_r = {}, {band}); 0 = the same path, lower is closer.",
        weights.w_t,
        weights.w_r
    );
    outln!(
        "m       the number of samples compared: the shorter trajectory's length (the longer\n        \
         one is resampled to it, lerp/slerp)."
    );
    outln!(
        "TCP-PI  position instability: the mean absolute first difference of the positions\n        \
         per axis, averaged over x, y, z (Valle et al. 2025's code); lower is steadier."
    );
    outln!(
        "TCP-VI  velocity instability: the mean absolute second difference / 2 per axis,\n        \
         averaged over the axes (what the inspection paper calls TCP-PI, \"based on\n        \
         second-order differences\"); lower is steadier."
    );
    if [
        scores.tcp_pi_pred,
        scores.tcp_pi_ref,
        scores.tcp_vi_pred,
        scores.tcp_vi_ref,
    ]
    .iter()
    .any(Option::is_none)
    {
        outln!("n/a     not defined: TCP-PI needs at least 2 poses, TCP-VI at least 3.");
    }
}

/// The JSON output of `eval actions`, in this key order.
#[derive(Serialize)]
struct ActionScores {
    similarity: f64,
    per_step: Vec<f64>,
}

fn actions(
    pred_path: &Path,
    ref_path: &Path,
    weights: Weights,
    format: Format,
) -> Result<(), Failure> {
    let (pred, reference) = load_pair(pred_path, ref_path, parse_action_vectors)?;
    let empty: Vec<String> = [(pred_path, &pred), (ref_path, &reference)]
        .iter()
        .filter(|(_, v)| v.is_empty())
        .map(|(p, _)| {
            format!(
                "`{}`: the list is empty; at least one action is needed",
                p.display()
            )
        })
        .collect();
    if !empty.is_empty() {
        return Err(Failure {
            code: 1,
            messages: empty,
        });
    }
    let result = action_similarity(&pred, &reference, weights).map_err(|e| match e {
        MetricError::LengthMismatch { pred: p, truth: t } => Failure::content(format!(
            "`{}` has {p} actions but `{}` has {t}; the lists must have the same length",
            pred_path.display(),
            ref_path.display()
        )),
        MetricError::NonFinite { input: "truth", .. } => {
            Failure::content(format!("`{}`: {e}", ref_path.display()))
        }
        e => Failure::content(format!("`{}`: {e}", pred_path.display())),
    })?;
    let scores = ActionScores {
        similarity: result.mean,
        per_step: result.per_step,
    };
    match format {
        Format::Json => outln!("{}", to_json(&scores)),
        Format::Human => {
            outln!(
                "similarity {}   (mean of {} steps; w_t = {}, w_r = {})",
                num(scores.similarity),
                scores.per_step.len(),
                weights.w_t,
                weights.w_r
            );
            outln!();
            outln!("{:>6}  similarity", "step");
            for (i, s) in scores.per_step.iter().enumerate() {
                outln!("{i:>6}  {}", num(*s));
            }
            outln!();
            outln!(
                "s_i = 1 − θ_i/π, θ_i the angle between [w_t·t ; w_r·γ] of pred and ref (1 = same\n\
                 direction, 0.5 = orthogonal, 0 = opposite); similarity = the mean of the s_i."
            );
        }
    }
    Ok(())
}

fn to_json<T: Serialize>(value: &T) -> String {
    // Serialising these plain structs cannot fail; non-finite numbers become null.
    serde_json::to_string(value).unwrap_or_else(|_| "null".into())
}

/// A number for the human table: six significant digits, exponent notation when very
/// small or large.
fn num(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-4..1e6).contains(&a) {
        return format!("{v:.5e}");
    }
    let decimals = (5 - a.log10().floor() as i32).clamp(0, 10) as usize;
    format!("{v:.decimals$}")
}
