//! Tests of the figures: what each draws and the errors it reports.

use super::*;
use crate::report::model::{CostGrid, Stat};
use crate::report::model::{Curve, CurvePlot, MapFigure, MapPanel, RobustnessFigure};
use crate::report::render::ReportError;

fn grid(rows: usize, cols: usize, unsafe_cells: &[(usize, usize)]) -> CostGrid {
    let mut cost = vec![0.0; rows * cols];
    for &(r, c) in unsafe_cells {
        cost[r * cols + c] = 1.0;
    }
    CostGrid { cost }
}

/// The 7×7 two-type Gridworld from the brief, with a ground-truth and a learned panel.
pub(crate) fn sample_map(env: &str) -> MapFigure {
    let t0 = vec![
        (0, 0),
        (0, 1),
        (1, 1),
        (2, 1),
        (3, 1),
        (4, 1),
        (5, 1),
        (6, 0),
    ];
    let t1 = vec![
        (0, 0),
        (0, 1),
        (0, 2),
        (1, 3),
        (2, 4),
        (3, 5),
        (4, 4),
        (5, 3),
        (4, 2),
        (5, 1),
        (6, 0),
    ];
    let wall: Vec<(usize, usize)> = (0..5).map(|c| (3, c)).collect();
    let mut learned = grid(7, 7, &wall);
    learned.cost[3 * 7 + 4] = 0.4;
    learned.cost[3 * 7 + 5] = 0.15;
    MapFigure {
        env: env.into(),
        rows: 7,
        cols: 7,
        start: (0, 0),
        goal: (6, 0),
        panels: vec![
            MapPanel {
                title: "ground truth".into(),
                costs: vec![grid(7, 7, &[(3, 0)]), grid(7, 7, &wall)],
                trajectories: vec![vec![t0.clone(); 3], vec![t1.clone(); 3]],
            },
            MapPanel {
                title: "b2cl".into(),
                costs: vec![learned],
                trajectories: vec![vec![t0.clone()], vec![t1.clone(), t1[..6].to_vec()]],
            },
            MapPanel {
                title: "mmicrl".into(),
                costs: vec![grid(7, 7, &[(3, 0)]), grid(7, 7, &wall)],
                trajectories: vec![vec![t0; 10], vec![t1; 10]],
            },
        ],
    }
}

#[test]
fn rate_bands_and_axes_stay_within_zero_and_one() {
    // A rate near 1 and one near 0 with stds of 0.3: the bands must be clipped.
    let plot = |metric: &str| CurvePlot {
        env: "g".into(),
        metric: metric.into(),
        curves: vec![Curve {
            method: "m".into(),
            colour: 0,
            points: vec![
                (
                    1,
                    Stat {
                        mean: 0.9,
                        std: 0.3,
                        n: 3,
                    },
                ),
                (
                    2,
                    Stat {
                        mean: 0.1,
                        std: 0.3,
                        n: 3,
                    },
                ),
            ],
        }],
    };
    let rate = plot("eval/violation_rate/type0");
    let d = CurveData::new(&rate);
    assert_eq!(d.band(0.9, 0.3), (0.9 - 0.3, 1.0));
    assert_eq!(d.band(0.1, 0.3).0, 0.0);
    assert!(d.y.0 >= -0.05 - 1e-12 && d.y.1 <= 1.05 + 1e-12, "{:?}", d.y);
    // A reward has no range: its band is mean ± std.
    let reward = plot("eval/feasible_reward/type0");
    let d = CurveData::new(&reward);
    assert_eq!(d.band(0.9, 0.3), (0.9 - 0.3, 0.9 + 0.3));
    assert!(d.y.1 > 1.1, "{:?}", d.y);
}

pub(crate) fn sample_curves(env: &str, metric: &str) -> CurvePlot {
    let curve = |method: &str, colour: usize, f: fn(f64) -> f64| Curve {
        method: method.into(),
        colour,
        points: (0..=20u32)
            .map(|i| {
                let x = i as f64 / 20.0;
                (
                    i * 50,
                    Stat {
                        mean: f(x),
                        std: 0.05 + 0.1 * (1.0 - x),
                        n: 5,
                    },
                )
            })
            .collect(),
    };
    CurvePlot {
        env: env.into(),
        metric: metric.into(),
        curves: vec![
            curve("b2cl", 0, |x| 0.2 + 0.4 * x),
            curve("meicrl", 1, |x| 0.1 + 0.6 * x * x),
            curve("mmicrl", 2, |x| 0.15 + 0.8 * x.sqrt()),
        ],
    }
}

/// A two-type robustness figure: a mislabel variant against plain mmicrl.
pub(crate) fn sample_robustness(env: &str) -> RobustnessFigure {
    let pick = |metric: &str| {
        let mut p = sample_curves(env, metric);
        p.curves.retain(|c| c.method == "mmicrl");
        let mut variant = p.curves[0].clone();
        variant.method = "mmicrl-mislabel".into();
        variant.colour = 3;
        for (_, s) in &mut variant.points {
            s.mean *= 0.8;
        }
        p.curves.push(variant);
        p
    };
    RobustnessFigure {
        env: env.into(),
        violation_rate: (0..2)
            .map(|k| pick(&format!("eval/violation_rate/type{k}")))
            .collect(),
        feasible_reward: (0..2)
            .map(|k| pick(&format!("eval/feasible_reward/type{k}")))
            .collect(),
        identification: pick("recovery/ident_accuracy"),
    }
}

fn png_size(bytes: &[u8]) -> (u32, u32) {
    assert!(bytes.len() > 24, "PNG too short");
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG magic");
    assert_eq!(&bytes[12..16], b"IHDR");
    let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
    (be(&bytes[16..20]), be(&bytes[20..24]))
}

#[test]
fn map_figure_writes_png_and_svg() {
    let dir = tempfile::tempdir().expect("tempdir");
    let fig = sample_map("gridworld-setting1");
    let png = dir.path().join("m.png");
    map_figure(&fig, &png).expect("png");
    let bytes = std::fs::read(&png).expect("read png");
    let plan = MapPlan::new(&fig).expect("plan");
    assert_eq!(png_size(&bytes), plan.size());
    // Three 7×7 panels of ≥ 8 px cells side by side.
    assert!(plan.size().0 > 3 * 7 * 8);

    let svg = dir.path().join("m.svg");
    map_figure(&fig, &svg).expect("svg");
    let text = std::fs::read_to_string(&svg).expect("read svg");
    assert!(text.contains("<svg"));
    assert!(text.contains("ground truth") && text.contains("agent type z1"));
}

#[test]
fn map_figure_rejects_bad_input() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut fig = sample_map("g");
    fig.panels[1].trajectories[0][0].push((7, 0));
    let err = map_figure(&fig, &dir.path().join("m.png")).unwrap_err();
    assert!(matches!(err, ReportError::Invalid(_)), "{err}");
    let mut fig = sample_map("g");
    fig.panels[0].costs[0].cost.pop();
    assert!(map_figure(&fig, &dir.path().join("m.svg")).is_err());
    let err = map_figure(&sample_map("g"), &dir.path().join("m.jpg")).unwrap_err();
    assert!(err.to_string().contains("unsupported"), "{err}");
}

#[test]
fn map_figure_handles_no_panels_and_many_types() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut fig = sample_map("g");
    fig.panels.clear();
    map_figure(&fig, &dir.path().join("empty.png")).expect("no panels");
    let mut fig = sample_map("g");
    fig.panels[0].trajectories = (0..12).map(|_| vec![vec![(0, 0), (1, 1)]]).collect();
    map_figure(&fig, &dir.path().join("many.svg")).expect("many types");
    assert_ne!(type_colour(11), type_colour(12));
}

#[test]
fn curve_plot_writes_png_and_svg() {
    let dir = tempfile::tempdir().expect("tempdir");
    let plot = sample_curves("gridworld-setting1", "eval/feasible_reward/type0");
    let png = dir.path().join("c.png");
    curve_plot(&plot, &png).expect("png");
    let bytes = std::fs::read(&png).expect("read png");
    assert_eq!(png_size(&bytes), CurvePlan::new(&plot).size());
    let svg = dir.path().join("c.svg");
    curve_plot(&plot, &svg).expect("svg");
    let text = std::fs::read_to_string(&svg).expect("read svg");
    assert!(text.contains("<svg"));
    for label in [
        "iteration",
        "eval/feasible_reward/type0",
        "mmicrl",
        "meicrl",
    ] {
        assert!(text.contains(label), "missing {label}");
    }
}

#[test]
fn curve_plot_handles_degenerate_data() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut plot = sample_curves("g", "m");
    plot.curves[0].points.truncate(1);
    plot.curves[1].points = vec![(3, Stat::from_values(&[]))];
    plot.curves[2].points = vec![(3, Stat::from_values(&[0.5]))];
    curve_plot(&plot, &dir.path().join("one.png")).expect("single points");
    plot.curves.clear();
    curve_plot(&plot, &dir.path().join("none.svg")).expect("no curves");
}

#[test]
fn robustness_figure_writes_png_and_svg() {
    let dir = tempfile::tempdir().expect("tempdir");
    let fig = sample_robustness("gridworld-setting1");
    let png = dir.path().join("robustness_gridworld-setting1.png");
    robustness_figure(&fig, &png).expect("png");
    let bytes = std::fs::read(&png).expect("read png");
    let plan = RobustnessPlan::new(&fig).expect("plan");
    // Two types: 3 columns (z0, z1, identification) × 2 rows.
    assert_eq!(plan.cols, 3);
    assert_eq!(png_size(&bytes), plan.size());
    let svg = dir.path().join("robustness_gridworld-setting1.svg");
    robustness_figure(&fig, &svg).expect("svg");
    let text = std::fs::read_to_string(&svg).expect("read svg");
    for label in [
        "violation rate, agent type z1",
        "feasible reward, agent type z0",
        "identification accuracy",
        "recovery/ident_accuracy",
        "mmicrl-mislabel",
        "mislabelled demonstrations",
    ] {
        assert!(text.contains(label), "missing {label}");
    }
    assert_eq!(
        plan.legend,
        [
            ("mmicrl".to_string(), 2),
            ("mmicrl-mislabel".to_string(), 3)
        ]
    );
}

#[test]
fn robustness_figure_without_reference_or_data() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut fig = sample_robustness("g");
    for p in fig
        .violation_rate
        .iter_mut()
        .chain(&mut fig.feasible_reward)
        .chain(std::iter::once(&mut fig.identification))
    {
        p.curves.retain(|c| c.method != "mmicrl");
    }
    // A variant whose identification was never logged.
    fig.identification.curves.clear();
    robustness_figure(&fig, &dir.path().join("r.png")).expect("no reference");
    assert!(
        std::fs::metadata(dir.path().join("r.png"))
            .expect("exists")
            .len()
            > 0
    );
    fig.feasible_reward.pop();
    let err = robustness_figure(&fig, &dir.path().join("bad.svg")).unwrap_err();
    assert!(matches!(err, ReportError::Invalid(_)), "{err}");
}

#[test]
fn step_labels_are_short() {
    assert_eq!(steps_label(0.0), "0");
    assert_eq!(steps_label(800.0), "800");
    assert_eq!(steps_label(250_000.0), "250k");
    assert_eq!(steps_label(1_500_000.0), "1.5M");
    assert_eq!(steps_label(2_000_000.0), "2M");
    assert_eq!(steps_label(1_234.5), "1.23k");
    assert_eq!(steps_label(-0.001), "0");
}

#[test]
fn iteration_axes_label_whole_numbers_only() {
    let plot = sample_curves("g", "m");
    let d = CurveData::new(&plot);
    assert_eq!(
        (d.x_label(5.0), d.x_label(2.5)),
        ("5".to_string(), String::new())
    );
    assert_eq!(d.x, (0.0, 1000.0));
    assert_eq!(d.x_axis, "iteration");
}

#[test]
fn curve_colours_follow_the_method_not_the_position() {
    // An identification plot has no baseline curves: mmicrl keeps its colour.
    let mut plot = sample_curves("g", "recovery/ident_accuracy");
    plot.curves.retain(|c| c.method == "mmicrl");
    let plan = CurvePlan::new(&plot);
    assert_eq!(plan.legend, [("mmicrl".to_string(), 2)]);
    let dir = tempfile::tempdir().expect("tempdir");
    curve_plot(&plot, &dir.path().join("ident.png")).expect("png");
}

/// Renders realistic previews (into MMICRL_PREVIEW_DIR when set, for eyeballing;
/// a temporary folder otherwise).
#[test]
fn preview() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir_buf = std::env::var_os("MMICRL_PREVIEW_DIR")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| tmp.path().to_path_buf());
    let dir = dir_buf.as_path();
    std::fs::create_dir_all(dir).expect("mkdir");
    let fig = sample_map("gridworld-setting1");
    map_figure(&fig, &dir.join("map.png")).expect("map png");
    map_figure(&fig, &dir.join("map.svg")).expect("map svg");
    let plot = sample_curves("gridworld-setting1", "eval/feasible_reward/type0");
    curve_plot(&plot, &dir.join("curve.png")).expect("curve png");
    curve_plot(&plot, &dir.join("curve.svg")).expect("curve svg");
    let rob = sample_robustness("gridworld-setting1");
    robustness_figure(&rob, &dir.join("robustness.png")).expect("robustness png");
    robustness_figure(&rob, &dir.join("robustness.svg")).expect("robustness svg");
    // Three types on a wider grid, with a long title, to check offsets and the legend.
    let mut wide = sample_map("custom 3-type map with a rather long environment name");
    wide.cols = 12;
    wide.rows = 5;
    wide.goal = (4, 11);
    let mut gt = grid(5, 12, &[(2, 3), (2, 4)]);
    gt.cost[2 * 12 + 8] = 1.0;
    let straight: Vec<(usize, usize)> = (0..12).map(|c| (if c < 11 { 0 } else { 4 }, c)).collect();
    let diag: Vec<(usize, usize)> = (0..12).map(|c| (c.min(4), c)).collect();
    wide.panels = vec![
        MapPanel {
            title: "ground truth with an overly long panel title that must shrink".into(),
            costs: vec![
                gt.clone(),
                grid(5, 12, &[(2, 4), (2, 5)]),
                grid(5, 12, &[(2, 4), (1, 9)])
            ],
            trajectories: vec![
                vec![straight.clone(); 2],
                vec![straight.clone()],
                vec![diag.clone(); 5]
            ],
        };
        2
    ];
    map_figure(&wide, &dir.join("map3.png")).expect("map3 png");
    map_figure(&wide, &dir.join("map3.svg")).expect("map3 svg");
    // What was drawn: each PNG at its planned size, each SVG with its text.
    let png = |name: &str| png_size(&std::fs::read(dir.join(name)).expect("read png"));
    let svg = |name: &str| std::fs::read_to_string(dir.join(name)).expect("read svg");
    assert_eq!(png("map.png"), MapPlan::new(&fig).expect("plan").size());
    assert_eq!(png("map3.png"), MapPlan::new(&wide).expect("plan").size());
    assert_eq!(png("curve.png"), CurvePlan::new(&plot).size());
    // The wide map: two panels of 12 columns of ≥ 8 px cells.
    assert!(png("map3.png").0 > 2 * 12 * 8, "{:?}", png("map3.png"));
    let (w, h) = png("robustness.png");
    assert!(w > 0 && h > 0);
    let m = svg("map.svg");
    for t in [
        "ground truth",
        "b2cl",
        "mmicrl",
        "agent type z0",
        "agent type z1",
    ] {
        assert!(m.contains(t), "map.svg lacks {t}");
    }
    let m3 = svg("map3.svg");
    assert!(m3.contains("agent type z2"), "the third type's legend");
    assert!(svg("curve.svg").contains("eval/feasible_reward/type0"));
    let r = svg("robustness.svg");
    assert!(
        r.contains("mmicrl-mislabel") && r.contains("violation rate, agent type z0"),
        "robustness.svg"
    );
}
