//! The eye's fold over a shot, written once for `map`, resume and the
//! farm's `plan`: a [`Planner`] primed as the adaptation model needs, and
//! each frame's time step from its number (a gap counts as elapsed time).

use super::{FramePlan, PlanState, Planner};
use crate::adapt::Model;
use crate::config::Config;
use crate::stats::FrameStats;
use crate::view::View;

/// A planner stepping through a shot in frame order.
#[derive(Debug, Clone)]
pub struct Fold {
    planner: Planner,
    /// Seconds between consecutive frame numbers.
    dt_s: f64,
    /// The number of the frame planned last (`None`: none yet, or an
    /// unnumbered one).
    prev: Option<i64>,
}

impl Fold {
    /// How many of a shot's `n` leading frames the fold needs the
    /// statistics of before its first step: all of them for shot pooling
    /// (`--adaptation shot`), the pre-roll, or none.
    pub fn primer_len(config: &Config, n: usize) -> usize {
        if config.adaptation.model == Model::Shot {
            n
        } else if config.preroll_frames > 1 {
            config.preroll_frames.min(n)
        } else {
            0
        }
    }

    /// A fold from the start of a shot of `view`, `dt_s` seconds a frame,
    /// primed with the statistics of its first [`Fold::primer_len`] frames.
    pub fn new(config: &Config, view: View, dt_s: f64, primer: &[FrameStats]) -> Fold {
        let mut planner = Planner::new(config, view);
        if !primer.is_empty() {
            planner.prime(primer);
        }
        Fold { planner, dt_s, prev: None }
    }

    /// A fold that continues from `state`, saved after the frame numbered
    /// `prev`: its steps give the bytes an uninterrupted fold gives.
    pub fn resume(config: &Config, view: View, dt_s: f64, state: PlanState, prev: Option<i64>) -> Fold {
        Fold { planner: Planner::resume(config, view, state), dt_s, prev }
    }

    /// Plans the next frame, numbered `number`.
    pub fn step(&mut self, number: Option<i64>, stats: &FrameStats) -> FramePlan {
        let dt_s = match (self.prev, number) {
            (Some(a), Some(b)) => (b - a).max(1) as f64 * self.dt_s,
            _ => self.dt_s,
        };
        self.prev = number;
        self.planner.plan(stats, dt_s)
    }

    /// The state after the frames planned so far (for a checkpoint).
    pub fn state(&self) -> &PlanState {
        self.planner.state()
    }
}
