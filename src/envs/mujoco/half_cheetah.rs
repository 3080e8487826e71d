//! Blocked Half-Cheetah (`HCWithPos-v0`): gymnasium's half_cheetah.xml, frame
//! skip 5, reward |Δx|/dt − 0.1‖a‖², 1000 steps, thresholds ±3.

use super::{ResetNoise, StepView, Task};

/// The Blocked Half-Cheetah task (see the module docs).
pub struct HalfCheetah;

impl Task for HalfCheetah {
    fn name(&self) -> &'static str {
        "blocked-half-cheetah"
    }
    fn title(&self) -> &'static str {
        "Blocked Half-Cheetah"
    }
    fn model_file(&self) -> &'static str {
        "half_cheetah.xml"
    }
    fn frame_skip(&self) -> usize {
        5
    }
    fn horizon(&self) -> usize {
        1000
    }
    fn threshold(&self) -> f64 {
        3.0
    }
    fn reset_noise(&self) -> ResetNoise {
        ResetNoise {
            qpos: 0.1,
            qvel: 0.1,
            qvel_normal: true,
            pin_root_x: false,
        }
    }
    fn reward(&self, s: &StepView) -> f64 {
        let ctrl: f64 = s.action.iter().map(|a| a * a).sum();
        ((s.x_after - s.x_before) / s.dt).abs() - 0.1 * ctrl
    }
    fn table1_dims(&self) -> usize {
        24
    }
}
