//! Online refinement of the depth camera → ZED-left transform (#19): each frame's alignment
//! ([`crate::align`]) is an estimate of the whole transform, and a [`Refiner`] moves the transform in
//! use towards the median of the last frames' estimates, a bounded step a frame.
//!
//! Why a median of absolute estimates: each estimate is a full transform, not a step, so estimates made
//! at older transforms stay valid evidence; one bad frame (a scene change between the depth and the
//! ZED capture, leaves moving, a stereo blunder) is one outlier the median ignores, and the gain below
//! one averages the estimates' noise over frames. A frame with no alignment, or one whose residuals
//! say the depth and the ZED saw different scenes, is held back with the reason.

use std::collections::VecDeque;

use nalgebra::{Isometry3, Point3, Vector6};

use crate::align::{image_motion, motion, AlignError, Alignment};
use crate::Registration;

/// How estimates are judged and applied.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefineParams {
    /// A frame's alignment whose median residual is above this does not fit: the depth and the views
    /// (ln grey level) or the stereo disparity (px) do not show the same scene (moved leaves, a scene
    /// change between the captures).
    pub max_photometric_residual: f64,
    pub max_disparity_residual: f64,
    /// …or whose share of depth points within the robust cutoff is below this.
    pub min_inlier_share: f64,
    /// Estimates kept; the transform moves once `min_estimates` are in, towards their median.
    pub window: usize,
    pub min_estimates: usize,
    /// Share of the way to the median taken a frame.
    pub gain: f64,
    /// Largest mean image motion of a step (px).
    pub max_step_px: f64,
}

impl Default for RefineParams {
    fn default() -> Self {
        RefineParams {
            // Measured on the simulator: 0.016 and 75 % for the frame's own views, 0.047 and 33 % for
            // another scene's.
            max_photometric_residual: 0.03,
            max_disparity_residual: 0.5,
            min_inlier_share: 0.5,
            window: 5,
            min_estimates: 3,
            gain: 0.7,
            max_step_px: 3.0,
        }
    }
}

/// Why a frame's evidence was not used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Hold {
    #[error("no transform found: {0}")]
    NoAlignment(#[from] AlignError),
    #[error("the depth and the ZED disagree (median residual {residual:.3}, at most {max:.3}; {:.0} % of the points fit): the scene moved between the captures or changed", share * 100.0)]
    Disagree { residual: f64, max: f64, share: f64 },
}

/// What one frame did to the transform.
#[derive(Debug, Clone, PartialEq)]
pub enum Step {
    /// Moved by this mean image motion (px).
    Moved(f64),
    /// The frame's estimate was kept; `have` of `need` before the transform moves.
    Gathering { have: usize, need: usize },
    /// The frame's evidence was not used: the transform holds.
    Held(Hold),
}

impl std::fmt::Display for Step {
    /// As the `RegistrationCheck` status and `register refine --bag` report it.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Step::Moved(px) => write!(f, "moved {px:.2} px"),
            Step::Gathering { have, need } => write!(f, "gathering {have} of {need}"),
            Step::Held(hold) => write!(f, "held: {hold}"),
        }
    }
}

/// The transform in use and the evidence gathered for it.
#[derive(Debug, Clone)]
pub struct Refiner {
    transform: Isometry3<f64>,
    estimates: VecDeque<Isometry3<f64>>,
    params: RefineParams,
    /// Frames whose estimate was used, and the last reason a frame was held.
    pub used: u64,
    pub last_hold: Option<Hold>,
}

impl Refiner {
    pub fn new(initial: Isometry3<f64>, params: RefineParams) -> Self {
        Refiner {
            transform: initial,
            estimates: VecDeque::with_capacity(params.window),
            params,
            used: 0,
            last_hold: None,
        }
    }

    /// The transform to register with.
    pub fn transform(&self) -> Isometry3<f64> {
        self.transform
    }

    /// Takes one frame's alignment; `points` (depth camera frame, e.g. [`align::depth_points`]) measure
    /// a step's image motion. Returns what the frame did.
    pub fn update(
        &mut self,
        reg: &Registration,
        points: &[Point3<f64>],
        alignment: Result<&Alignment, &AlignError>,
    ) -> Step {
        let estimate = alignment.map_err(|e| Hold::NoAlignment(e.clone())).and_then(|a| {
            let max = if a.photometric {
                self.params.max_photometric_residual
            } else {
                self.params.max_disparity_residual
            };
            let share = a.inliers as f64 / a.points.max(1) as f64;
            if a.median_residual > max || share < self.params.min_inlier_share {
                Err(Hold::Disagree {
                    residual: a.median_residual,
                    max,
                    share,
                })
            } else {
                Ok(a.transform)
            }
        });
        let estimate = match estimate {
            Ok(e) => e,
            Err(hold) => {
                self.last_hold = Some(hold.clone());
                return Step::Held(hold);
            }
        };
        self.used += 1;
        if self.estimates.len() == self.params.window.max(1) {
            self.estimates.pop_front();
        }
        self.estimates.push_back(estimate);
        if self.estimates.len() < self.params.min_estimates {
            return Step::Gathering {
                have: self.estimates.len(),
                need: self.params.min_estimates,
            };
        }
        // The median, component by component, of the estimates as motions from the transform in use.
        let motions: Vec<Vector6<f64>> = self
            .estimates
            .iter()
            .map(|e| {
                let m = e * self.transform.inverse();
                let mut v = Vector6::zeros();
                v.fixed_rows_mut::<3>(0).copy_from(&m.translation.vector);
                v.fixed_rows_mut::<3>(3).copy_from(&m.rotation.scaled_axis());
                v
            })
            .collect();
        let median = Vector6::from_fn(|i, _| {
            let mut values: Vec<f64> = motions.iter().map(|m| m[i]).collect();
            values.sort_by(f64::total_cmp);
            let n = values.len();
            if n % 2 == 1 {
                values[n / 2]
            } else {
                0.5 * (values[n / 2 - 1] + values[n / 2])
            }
        });
        let mut step = median * self.params.gain;
        let moved = image_motion(reg, points, &self.transform, &(motion(&step) * self.transform));
        if moved > self.params.max_step_px {
            step *= self.params.max_step_px / moved;
        }
        self.transform = motion(&step) * self.transform;
        Step::Moved(moved.min(self.params.max_step_px))
    }
}
