//! The report's input: everything a table or figure needs, already aggregated
//! from the store. Rendering (`table.rs`, `figures.rs`) never touches SQL;
//! collecting (`collect.rs`) never draws.

use serde::Serialize;

/// Mean, sample standard deviation (n-1; 0 when n == 1) and count over seeds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Stat {
    /// Mean over seeds (NaN when n = 0).
    pub mean: f64,
    /// Sample standard deviation over seeds (0 when n = 1, NaN when n = 0).
    pub std: f64,
    /// Number of seeds.
    pub n: usize,
}

impl Stat {
    /// Aggregates per-seed values. An empty slice gives NaN mean, n = 0.
    pub fn from_values(values: &[f64]) -> Stat {
        let n = values.len();
        if n == 0 {
            return Stat {
                mean: f64::NAN,
                std: f64::NAN,
                n: 0,
            };
        }
        let mean = values.iter().sum::<f64>() / n as f64;
        let std = if n > 1 {
            (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n as f64 - 1.0)).sqrt()
        } else {
            0.0
        };
        Stat { mean, std, n }
    }
}

/// One row of the Gridworld table: one environment × method × true agent type.
#[derive(Debug, Clone, Serialize)]
pub struct TableRow {
    /// Environment label, e.g. "gridworld-setting1" or a custom map's name.
    pub env: String,
    /// Method label, e.g. "b2cl", "meicrl", "mmicrl-mislabel".
    pub method: String,
    /// True agent type (0-based).
    pub agent_type: usize,
    /// Feasible cumulative reward (sum of rewards strictly before the first violation).
    pub feasible_reward: Stat,
    /// Fraction of evaluation episodes with at least one violation, in [0, 1].
    pub violation_rate: Stat,
    /// Fraction of evaluation episodes that reached the goal, in [0, 1].
    pub reach_rate: Stat,
    /// Final-iteration `recovery/iou/type{k}`: IoU between the cells the learned
    /// constraint of this type marks unsafe (cost > 0.5) and the true unsafe cells.
    pub constraint_iou: Stat,
    /// Final-iteration `recovery/ident_accuracy` of this (env, method), the same on
    /// every type row; n = 0 for methods that do not identify types (the baselines).
    pub identification: Stat,
    /// Seeds with at least one violating evaluation episode.
    pub violating_seeds: usize,
    /// Seeds whose every evaluation episode reached the goal.
    pub reaching_seeds: usize,
}

/// A cell path through the grid, (row, col) per visited state, start first.
pub type CellPath = Vec<(usize, usize)>;

/// One learned model's (or the true) constraint over the grid.
#[derive(Debug, Clone, Serialize)]
pub struct CostGrid {
    /// Row-major rows × cols values in [0, 1]: 1 = unsafe (cost), 0 = safe.
    pub cost: Vec<f64>,
}

/// A panel of a Figure-2-style picture: a cost map plus trajectories coloured by agent type.
#[derive(Debug, Clone, Serialize)]
pub struct MapPanel {
    /// Panel title, e.g. "ground truth" or "b2cl".
    pub title: String,
    /// One cost grid per agent type (true types for ground truth; for a learned
    /// single-constraint method there is one grid shared by all types, so this has length 1).
    pub costs: Vec<CostGrid>,
    /// Trajectories per agent type: `trajectories[k]` are drawn in colour k.
    pub trajectories: Vec<Vec<CellPath>>,
}

/// All panels of one environment (a row of paper Figure 2).
#[derive(Debug, Clone, Serialize)]
pub struct MapFigure {
    /// Environment label.
    pub env: String,
    /// Rows of the grid.
    pub rows: usize,
    /// Columns of the grid.
    pub cols: usize,
    /// The start cell, (row, col).
    pub start: (usize, usize),
    /// The goal cell, (row, col).
    pub goal: (usize, usize),
    /// Ground truth first, then one panel per method.
    pub panels: Vec<MapPanel>,
}

/// The x value of a learning curve's points: what its x axis counts.
pub trait CurveX: Copy + Serialize {
    /// The x axis's title.
    const AXIS: &'static str;
    /// Whether only whole numbers are meaningful ticks.
    const WHOLE: bool;
    /// The point's position on the x axis.
    fn value(self) -> f64;
}

/// Iterations (the Gridworld's and the generic curves' axis).
impl CurveX for u32 {
    const AXIS: &'static str = "iteration";
    const WHOLE: bool = true;
    fn value(self) -> f64 {
        self as f64
    }
}

/// The mean over seeds of `train/env_steps` at an iteration: the axis of the
/// MuJoCo learning curves (paper Figures 4 and 5).
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd, Serialize)]
pub struct EnvSteps(pub f64);

impl CurveX for EnvSteps {
    const AXIS: &'static str = "environment steps";
    const WHOLE: bool = false;
    fn value(self) -> f64 {
        self.0
    }
}

/// One line of a learning-curve plot: a method's metric against `X` (iterations
/// unless said otherwise), over seeds.
#[derive(Debug, Clone, Serialize)]
pub struct Curve<X = u32> {
    /// Method label.
    pub method: String,
    /// The method's position in the experiment (spec order), so that a method keeps
    /// its colour in every plot, including those where other methods have no data.
    pub colour: usize,
    /// (x, statistic over seeds) sorted by x.
    pub points: Vec<(X, Stat)>,
}

/// One learning-curve plot: one environment × one metric, a line per method.
#[derive(Debug, Clone, Serialize)]
pub struct CurvePlot<X = u32> {
    /// Environment label.
    pub env: String,
    /// Metric name as stored, e.g. "eval/feasible_reward/type0".
    pub metric: String,
    /// One line per method with data.
    pub curves: Vec<Curve<X>>,
}

/// Paper Figure 5 for one environment: learning curves of the mislabelled-demonstration
/// variants of MMICRL against the unperturbed `mmicrl` (when the experiment has it).
#[derive(Debug, Clone, Serialize)]
pub struct RobustnessFigure<X = u32> {
    /// Environment label.
    pub env: String,
    /// `eval/violation_rate/type{k}` at index k, one per true type.
    pub violation_rate: Vec<CurvePlot<X>>,
    /// `eval/feasible_reward/type{k}` at index k, one per true type.
    pub feasible_reward: Vec<CurvePlot<X>>,
    /// `recovery/ident_accuracy`.
    pub identification: CurvePlot<X>,
}

/// Everything `report` renders for one experiment.
#[derive(Debug, Clone, Serialize)]
pub struct ReportInput {
    /// The experiment's name.
    pub experiment: String,
    /// Sorted by env, then method (in spec order), then agent type. MuJoCo
    /// environments are not here: they have paper Table 2 ([`ContinuousReport`]).
    pub table: Vec<TableRow>,
    /// One Figure-2 row per Gridworld environment.
    pub maps: Vec<MapFigure>,
    /// One learning-curve plot per (environment, metric).
    pub curves: Vec<CurvePlot>,
    /// One per Gridworld environment with a mislabel (robustness) variant; empty
    /// otherwise (the MuJoCo ones, against environment steps, are in [`ContinuousReport`]).
    pub robustness: Vec<RobustnessFigure>,
    /// The decomposition of MMICRL's outcome per Gridworld (environment, type);
    /// empty unless the experiment has MMICRL and at least one diagnostic variant.
    pub decomposition: Vec<DecompositionRow>,
}

/// One variant's final outcome for one (environment, type), over seeds.
#[derive(Debug, Clone, Serialize)]
pub struct VariantOutcome {
    /// The variant's method label in the experiment.
    pub method: String,
    /// Seeds with a final evaluation of this type.
    pub seeds: usize,
    /// Seeds with no violating episode and every episode at the goal.
    pub clean: usize,
    /// Seeds with at least one violating episode.
    pub violating: usize,
    /// Seeds with at least one episode that did not reach the goal.
    pub short: usize,
    /// `recovery/iou/type{k}`: the learned set against the true unsafe cells.
    pub iou: Stat,
    /// `recovery/iou_oracle/type{k}`: the learned set against the oracle's.
    pub iou_oracle: Stat,
    /// `recovery/ident_accuracy`; n = 0 for a variant that does not identify.
    pub identification: Stat,
}

impl VariantOutcome {
    /// Clean on every seed (and there is at least one).
    pub fn is_clean(&self) -> bool {
        self.seeds > 0 && self.clean == self.seeds
    }
}

/// The first stage of the pipeline that a (environment, type) cell fails at.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Stage {
    /// MMICRL is clean on every seed.
    Clean,
    /// MMICRL fails, with the true types (`known_types`) it is clean.
    Identification,
    /// With the true types it still fails, but single-type MEICRL on the
    /// type's demonstrations alone is clean: the multi-modal loop loses it.
    MultiModal,
    /// Single-type MEICRL on the type's own demonstrations fails too.
    SingleType,
    /// A variant needed to tell is missing from the experiment.
    Unknown,
}

/// One row of the decomposition table: one Gridworld environment × true type.
#[derive(Debug, Clone, Serialize)]
pub struct DecompositionRow {
    /// Environment label.
    pub env: String,
    /// True agent type (0-based).
    pub agent_type: usize,
    /// MMICRL as configured by default.
    pub mmicrl: VariantOutcome,
    /// MMICRL with `known_types: true` (identification taken out).
    pub known_types: Option<VariantOutcome>,
    /// MEICRL with `per_type: true`: this type's demonstrations alone.
    pub single_type: Option<VariantOutcome>,
    /// `recovery/oracle_iou/type{k}`: the oracle's set against the true cells.
    pub oracle_iou: Stat,
    /// The first stage at which MMICRL fails for this cell.
    pub stage: Stage,
}

// ---------------------------------------------------------------------------
// The continuous (MuJoCo) results of paper section 5.2
// ---------------------------------------------------------------------------

/// A MuJoCo environment of the experiment: a column group of Table 2.
#[derive(Debug, Clone, Serialize)]
pub struct MujocoEnv {
    /// The run label, e.g. "blocked-half-cheetah".
    pub label: String,
    /// As the paper writes it, e.g. "Blocked Half-Cheetah".
    pub title: String,
    /// Type 0 may not go below −threshold, type 1 not above +threshold.
    pub threshold: f64,
    /// Number of agent types.
    pub n_types: usize,
}

impl MujocoEnv {
    /// The true boundary of type k: −threshold for type 0, +threshold otherwise.
    pub fn truth(&self, k: usize) -> f64 {
        if k == 0 {
            -self.threshold
        } else {
            self.threshold
        }
    }
}

/// One cell group of Table 2: one environment × method × true agent type, at the
/// final iteration, over seeds.
#[derive(Debug, Clone, Serialize)]
pub struct ContinuousRow {
    /// Environment label.
    pub env: String,
    /// Method label.
    pub method: String,
    /// True agent type (0-based).
    pub agent_type: usize,
    /// Feasible reward of the final evaluation.
    pub feasible_reward: Stat,
    /// In [0, 1].
    pub violation_rate: Stat,
}

/// An interquartile mean with its 95% stratified-bootstrap confidence interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Interval {
    /// Interquartile mean of the scores.
    pub iqm: f64,
    /// Lower end of the 95% confidence interval.
    pub low: f64,
    /// Upper end of the 95% confidence interval.
    pub high: f64,
}

/// One row of the IQM table (rliable-style aggregates over seeds).
#[derive(Debug, Clone, Serialize)]
pub struct IqmRow {
    /// Method label.
    pub method: String,
    /// None: every environment of the experiment (each env × type a stratum).
    pub env: Option<String>,
    /// None: every agent type.
    pub agent_type: Option<usize>,
    /// None where an aggregate would mix reward scales (the all-environment rows).
    pub feasible_reward: Option<Interval>,
    /// Violation rate, in [0, 1].
    pub violation_rate: Option<Interval>,
    /// Scores aggregated (seeds, times strata for the aggregates).
    pub n: usize,
}

/// How well one method's learned constraint finds one type's true boundary, at the
/// final iteration, over seeds.
#[derive(Debug, Clone, Serialize)]
pub struct BoundaryRow {
    /// Environment label.
    pub env: String,
    /// Method label.
    pub method: String,
    /// True agent type (0-based).
    pub agent_type: usize,
    /// The true boundary (−threshold for type 0, +threshold for type 1).
    pub truth: f64,
    /// Where φ crosses 0.5 along the root x, over the seeds where it does.
    pub x: Stat,
    /// |x − truth| over the same seeds.
    pub error: Stat,
    /// Seeds whose φ crosses 0.5, of `seeds`.
    pub found: usize,
    /// Seeds with a final evaluation.
    pub seeds: usize,
    /// Final `recovery/ident_accuracy` of this (env, method); n = 0 for the baselines.
    pub identification: Stat,
}

/// An expert's stored quality for one agent type (the mean over its gate episodes).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ExpertStats {
    /// Mean return of the expert's gate episodes.
    pub mean_return: f64,
    /// In [0, 1].
    pub violation_rate: f64,
    /// Mean root x at the end of the gate's episodes; None where it was not stored.
    pub final_x: Option<f64>,
}

/// One method against one type's expert, at the final iteration, over seeds.
#[derive(Debug, Clone, Serialize)]
pub struct ExpertRatio {
    /// Method label.
    pub method: String,
    /// Feasible reward / the expert's mean return, per seed; n = 0 where the
    /// expert's quality is unknown or its return is not positive.
    pub fraction: Stat,
    /// In [0, 1]; n = 0 where the method has no final evaluation here.
    pub violation_rate: Stat,
}

/// One row of the experts table: one environment × true agent type.
#[derive(Debug, Clone, Serialize)]
pub struct ExpertRow {
    /// Environment label.
    pub env: String,
    /// True agent type (0-based).
    pub agent_type: usize,
    /// The environment's threshold (sets the decimals of the final x).
    pub threshold: f64,
    /// None where the store has no quality (e.g. imported demonstrations).
    pub expert: Option<ExpertStats>,
    /// One per [`ExpertsTable::methods`], in that order.
    pub methods: Vec<ExpertRatio>,
}

/// The experts table (beyond the paper): each type's expert and how close each
/// method's agent of that type gets to its return.
#[derive(Debug, Clone, Default, Serialize)]
pub struct ExpertsTable {
    /// Every method of the experiment with a MuJoCo run, mislabel variants included,
    /// in spec order.
    pub methods: Vec<String>,
    /// Environments in spec order, then agent type.
    pub rows: Vec<ExpertRow>,
}

/// Paper Figure 3, one panel: where one method's agents went, per true type.
#[derive(Debug, Clone, Serialize)]
pub struct PositionsPanel {
    /// Method label.
    pub method: String,
    /// Runs pooled.
    pub seeds: usize,
    /// Per type: the fraction of that type's visited states in each bin.
    pub density: Vec<Vec<f64>>,
    /// Per type: the states pooled.
    pub states: Vec<usize>,
}

/// Paper Figure 3 for one environment: histograms of the root x of every state the
/// final evaluation episodes visited, a panel per method, on shared bins.
#[derive(Debug, Clone, Serialize)]
pub struct PositionsFigure {
    /// Environment label.
    pub env: String,
    /// Bin edges, ascending (one more than each density's length).
    pub edges: Vec<f64>,
    /// The true boundary of each type, drawn as vertical lines.
    pub truth: Vec<f64>,
    /// The panels: one per method, in spec order (the driving demonstrations
    /// figure has a single one).
    pub panels: Vec<PositionsPanel>,
    /// What is binned, for the axis and title (None: the root x).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub quantity: Option<String>,
}

/// Paper Figure 4 for one environment: feasible reward and violation rate per type
/// against environment steps, a line per method.
#[derive(Debug, Clone, Serialize)]
pub struct LearningFigure {
    /// Environment label.
    pub env: String,
    /// `eval/feasible_reward/type{k}` at index k.
    pub feasible_reward: Vec<CurvePlot<EnvSteps>>,
    /// `eval/violation_rate/type{k}` at index k.
    pub violation_rate: Vec<CurvePlot<EnvSteps>>,
}

/// Everything `report` renders for the MuJoCo environments of an experiment; empty
/// (no `envs`) for a Gridworld experiment.
#[derive(Debug, Clone, Default, Serialize)]
pub struct ContinuousReport {
    /// Table 2's environments, in spec order.
    pub envs: Vec<MujocoEnv>,
    /// Table 2's methods (its rows), in spec order.
    pub methods: Vec<String>,
    /// Sorted by env, method, agent type.
    pub rows: Vec<ContinuousRow>,
    /// Per (env, method, type), then one all-environment row per method.
    pub iqm: Vec<IqmRow>,
    /// Per (env, method, type), where the learned constraint crosses 0.5 against the truth.
    pub boundaries: Vec<BoundaryRow>,
    /// Each type's expert and each method's fraction of its return.
    pub experts: ExpertsTable,
    /// Paper Figure 3, one per environment.
    pub positions: Vec<PositionsFigure>,
    /// Paper Figure 4, one per environment.
    pub learning: Vec<LearningFigure>,
    /// Paper Figure 5 against environment steps, one per env with a mislabel variant.
    pub robustness: Vec<RobustnessFigure<EnvSteps>>,
}

impl ContinuousReport {
    /// Whether the experiment has no MuJoCo environment.
    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }
}

/// A whole report: the generic and Gridworld parts, and the MuJoCo parts.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// The generic and Gridworld parts.
    pub base: ReportInput,
    /// The MuJoCo parts (empty for a Gridworld experiment).
    pub continuous: ContinuousReport,
    /// The driving parts.
    pub driving: super::driving::DrivingReport,
}
