//! Blocked Swimmer (`SwimmerWithPos-v0`): gymnasium's swimmer.xml, frame skip
//! 4, reward |Δx|/dt − 1e-4‖a‖², 500 steps, thresholds ±0.01.

use super::{ResetNoise, StepView, Task};

/// The Blocked Swimmer task (see the module docs).
pub struct Swimmer;

impl Task for Swimmer {
    fn name(&self) -> &'static str {
        "blocked-swimmer"
    }
    fn title(&self) -> &'static str {
        "Blocked Swimmer"
    }
    fn model_file(&self) -> &'static str {
        "swimmer.xml"
    }
    fn frame_skip(&self) -> usize {
        4
    }
    fn horizon(&self) -> usize {
        500
    }
    fn threshold(&self) -> f64 {
        0.01
    }
    fn reset_noise(&self) -> ResetNoise {
        // gymnasium's ±0.1 on x would start half the episodes past the ±0.01
        // thresholds, a violation before the first action: x starts at 0. Its
        // ±0.1 on the velocities makes even a motionless swimmer drift past
        // ±0.01 in 99% of episodes: it starts at rest (docs/deviations.md 27).
        ResetNoise {
            qpos: 0.1,
            qvel: 0.0,
            qvel_normal: false,
            pin_root_x: true,
        }
    }
    fn reward(&self, s: &StepView) -> f64 {
        let ctrl: f64 = s.action.iter().map(|a| a * a).sum();
        ((s.x_after - s.x_before) / s.dt).abs() - 1e-4 * ctrl
    }
    fn table1_dims(&self) -> usize {
        12
    }
}
