//! Blocked Walker (`WalkerWithPos-v0`): gymnasium's walker2d.xml, frame skip 4,
//! reward |Δx|/dt + 1 − 1e-3‖a‖², 500 steps, thresholds ±0.1, and the
//! standard health termination (height in (0.8, 2), torso angle in (−1, 1)).

use super::{ResetNoise, StepView, Task};

/// The Blocked Walker task (see the module docs).
pub struct Walker;

impl Task for Walker {
    fn name(&self) -> &'static str {
        "blocked-walker"
    }
    fn title(&self) -> &'static str {
        "Blocked Walker"
    }
    fn model_file(&self) -> &'static str {
        "walker2d.xml"
    }
    fn frame_skip(&self) -> usize {
        4
    }
    fn horizon(&self) -> usize {
        500
    }
    fn threshold(&self) -> f64 {
        0.1
    }
    fn reset_noise(&self) -> ResetNoise {
        ResetNoise {
            qpos: 5e-3,
            qvel: 5e-3,
            qvel_normal: false,
            pin_root_x: false,
        }
    }
    fn reward(&self, s: &StepView) -> f64 {
        let ctrl: f64 = s.action.iter().map(|a| a * a).sum();
        ((s.x_after - s.x_before) / s.dt).abs() + 1.0 - 1e-3 * ctrl
    }
    fn terminated(&self, qpos: &[f64]) -> bool {
        let (height, angle) = (qpos[1], qpos[2]);
        !(height > 0.8 && height < 2.0 && angle > -1.0 && angle < 1.0)
    }
    fn table1_dims(&self) -> usize {
        24
    }
}
