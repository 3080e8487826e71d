//! Blocked Point: not in the paper. A unit mass on a rail (one slide joint,
//! viscous damping 1, a motor of ±1 N), frame skip 5 at 0.01 s, reward
//! Δx/dt − 0.01‖a‖², 100 steps, thresholds ±0.5 (type 0 violates below
//! −0.5, type 1 above 0.5, as in the other four). Unlike theirs, the reward
//! pays only for moving right, so type 1's constraint always binds: its
//! expert stops at 0.5, and a learner that has not learned type 1's
//! constraint runs past it. (With |Δx| either direction pays, and which side
//! an agent ends on is then partly the draw of its initial policy, so a
//! small test could pass without any constraint being learned.) Its physics
//! costs next to nothing, so a whole method learns on it in seconds: the
//! small case of the continuous loop's end-to-end tests.

use super::{ResetNoise, StepView, Task};

/// The Blocked Point task (see the module docs).
pub struct Point;

/// The model, inline: it is ours, not one of gymnasium's files.
const XML: &str = r#"<mujoco model="blocked-point">
  <option timestep="0.01"/>
  <worldbody>
    <body name="mass">
      <joint name="rootx" type="slide" axis="1 0 0" damping="1"/>
      <geom type="sphere" size="0.05" mass="1"/>
    </body>
  </worldbody>
  <actuator>
    <motor joint="rootx" ctrllimited="true" ctrlrange="-1 1" gear="1"/>
  </actuator>
</mujoco>
"#;

impl Task for Point {
    fn name(&self) -> &'static str {
        "blocked-point"
    }
    fn title(&self) -> &'static str {
        "Blocked Point"
    }
    fn model_file(&self) -> &'static str {
        "blocked-point.xml"
    }
    fn model_xml(&self) -> Option<&'static str> {
        Some(XML)
    }
    fn frame_skip(&self) -> usize {
        5
    }
    fn horizon(&self) -> usize {
        100
    }
    fn threshold(&self) -> f64 {
        0.5
    }
    fn reset_noise(&self) -> ResetNoise {
        // x starts at 0, the velocity within ±0.1 (so the seed matters):
        // which side a type ends on is its policy's doing.
        ResetNoise {
            qpos: 0.0,
            qvel: 0.1,
            qvel_normal: false,
            pin_root_x: true,
        }
    }
    fn reward(&self, s: &StepView) -> f64 {
        let ctrl: f64 = s.action.iter().map(|a| a * a).sum();
        (s.x_after - s.x_before) / s.dt - 0.01 * ctrl
    }
    fn table1_dims(&self) -> usize {
        // x, ẋ and the force: not in Table 1.
        3
    }
}
