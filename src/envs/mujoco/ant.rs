//! Blocked Ant (`AntWall-v0`): gymnasium's ant.xml, frame skip 5, 500 steps,
//! thresholds ±3. As the reference: reward = distance of the torso from the
//! origin + 1 (healthy) − 0.5‖a‖² − 5e-4‖clip(cfrc_ext)‖², never terminating;
//! the observation ends with the 14 bodies' contact forces (84 dims).

use super::{ResetNoise, StepView, Task};

/// The Blocked Ant task (see the module docs).
pub struct Ant;

/// qpos (15) + qvel (14): where the contact forces start in the observation.
const CONTACT_START: usize = 29;

impl Task for Ant {
    fn name(&self) -> &'static str {
        "blocked-ant"
    }
    fn title(&self) -> &'static str {
        "Blocked Ant"
    }
    fn model_file(&self) -> &'static str {
        "ant.xml"
    }
    fn frame_skip(&self) -> usize {
        5
    }
    fn horizon(&self) -> usize {
        500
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
    fn contact_start(&self) -> Option<usize> {
        Some(CONTACT_START)
    }
    fn reward(&self, s: &StepView) -> f64 {
        let ctrl: f64 = s.action.iter().map(|a| a * a).sum();
        let contact: f64 = s.obs[CONTACT_START..].iter().map(|f| f * f).sum();
        (s.x_after * s.x_after + s.y_after * s.y_after).sqrt() + 1.0 - 0.5 * ctrl - 5e-4 * contact
    }
    fn table1_dims(&self) -> usize {
        121
    }
}
