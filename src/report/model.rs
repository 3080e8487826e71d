//! The report's input: everything a table or figure needs, already aggregated
//! from the store. Rendering (`table.rs`, `figures.rs`) never touches SQL;
//! collecting (`collect.rs`) never draws.

use serde::Serialize;

/// Mean, sample standard deviation (n-1; 0 when n == 1) and count over seeds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Stat {
    pub mean: f64,
    pub std: f64,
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
    pub env: String,
    pub rows: usize,
    pub cols: usize,
    pub start: (usize, usize),
    pub goal: (usize, usize),
    /// Ground truth first, then one panel per method.
    pub panels: Vec<MapPanel>,
}

/// One line of a learning-curve plot: a method's metric against iteration, over seeds.
#[derive(Debug, Clone, Serialize)]
pub struct Curve {
    pub method: String,
    /// The method's position in the experiment (spec order), so that a method keeps
    /// its colour in every plot, including those where other methods have no data.
    pub colour: usize,
    /// (iteration, statistic over seeds) sorted by iteration.
    pub points: Vec<(u32, Stat)>,
}

/// One learning-curve plot: one environment × one metric, a line per method.
#[derive(Debug, Clone, Serialize)]
pub struct CurvePlot {
    pub env: String,
    /// Metric name as stored, e.g. "eval/feasible_reward/type0".
    pub metric: String,
    pub curves: Vec<Curve>,
}

/// Paper Figure 5 for one environment: learning curves of the mislabelled-demonstration
/// variants of MMICRL against the unperturbed `mmicrl` (when the experiment has it).
#[derive(Debug, Clone, Serialize)]
pub struct RobustnessFigure {
    pub env: String,
    /// `eval/violation_rate/type{k}` at index k, one per true type.
    pub violation_rate: Vec<CurvePlot>,
    /// `eval/feasible_reward/type{k}` at index k, one per true type.
    pub feasible_reward: Vec<CurvePlot>,
    /// `recovery/ident_accuracy`.
    pub identification: CurvePlot,
}

/// Everything `report` renders for one experiment.
#[derive(Debug, Clone, Serialize)]
pub struct ReportInput {
    pub experiment: String,
    /// Sorted by env, then method (in spec order), then agent type.
    pub table: Vec<TableRow>,
    pub maps: Vec<MapFigure>,
    pub curves: Vec<CurvePlot>,
    /// One per environment with a mislabel (robustness) variant; empty otherwise.
    pub robustness: Vec<RobustnessFigure>,
}
