//! Plant / ground / other labels: the ground is the largest plane (RANSAC on a sample, refined by least
//! squares over its inliers), plants are green (excess green 2G − R − B on chromaticity) or stand tall.

use nalgebra::{Matrix3, Vector3};

use crate::Cloud;

/// A point's class.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Label {
    Other = 0,
    Ground = 1,
    Plant = 2,
}

/// The plane n·p + offset = 0 with |n| = 1, oriented so that the camera (the origin) is above it:
/// `height(p)` is positive on the camera's side.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    pub normal: Vector3<f64>,
    pub offset: f64,
}

impl Plane {
    pub fn height(&self, p: &[f32; 3]) -> f64 {
        self.normal
            .dot(&Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64))
            + self.offset
    }

    /// Through three points; None when they are (nearly) collinear.
    fn through(a: Vector3<f64>, b: Vector3<f64>, c: Vector3<f64>) -> Option<Plane> {
        let n = (b - a).cross(&(c - a));
        let len = n.norm();
        (len > 1e-12).then(|| Plane::oriented(n / len, a))
    }

    /// The plane with normal `n` through `point`, flipped so that the origin has positive height.
    fn oriented(n: Vector3<f64>, point: Vector3<f64>) -> Plane {
        let offset = -n.dot(&point);
        if offset < 0.0 {
            Plane {
                normal: -n,
                offset: -offset,
            }
        } else {
            Plane { normal: n, offset }
        }
    }

    /// Least-squares plane of the points of `cloud` within `tolerance` of `self`: through their
    /// centroid, normal along the least-variance axis. One pass accumulating moments about a point
    /// of the current plane (so the sums stay well conditioned), over every point of small clouds and
    /// an even spread of about 100 000 of large ones (the fit is then as good, 4–6× sooner).
    fn refit(&self, cloud: &Cloud, tolerance: f64) -> Option<Plane> {
        let origin = -self.normal * self.offset;
        let (n, o, d) = (self.normal, origin, self.offset);
        // First and second moments: count, Σq, and the six distinct entries of Σqqᵀ.
        let mut m = [0.0f64; 10];
        let stride = (cloud.len() / 100_000).max(1);
        for p in cloud.xyz.iter().step_by(stride) {
            let (x, y, z) = (p[0] as f64, p[1] as f64, p[2] as f64);
            if (n.x * x + n.y * y + n.z * z + d).abs() <= tolerance {
                let (x, y, z) = (x - o.x, y - o.y, z - o.z);
                for (acc, v) in m
                    .iter_mut()
                    .zip([1.0, x, y, z, x * x, x * y, x * z, y * y, y * z, z * z])
                {
                    *acc += v;
                }
            }
        }
        let count = m[0];
        if count < 3.0 {
            return None;
        }
        let mean = Vector3::new(m[1], m[2], m[3]) / count;
        let outer = Matrix3::new(m[4], m[5], m[6], m[5], m[7], m[8], m[6], m[8], m[9]);
        let covariance = outer / count - mean * mean.transpose();
        let eigen = covariance.symmetric_eigen();
        let smallest = eigen.eigenvalues.imin();
        Some(Plane::oriented(
            eigen.eigenvectors.column(smallest).into_owned(),
            mean + origin,
        ))
    }
}

/// Segmentation settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentParams {
    /// Points within this distance (m) of the ground plane are its inliers.
    pub ground_tolerance: f64,
    /// RANSAC hypotheses, each scored on `sample` points.
    pub iterations: usize,
    pub sample: usize,
    /// Excess green ((2G − R − B) / (R + G + B)) above which a point is vegetation.
    pub excess_green: f64,
    /// Vegetation must stand at least this high (m) above the ground to be plant.
    pub plant_min_height: f64,
    /// Anything this high (m) above the ground is plant whatever its colour (stems, pale leaves, fruit)
    /// unless it has the ground's colour (`ground_colour_sigmas`).
    pub tall_height: f64,
    /// A tall point that is not green but within this many standard deviations (Mahalanobis, on
    /// chromaticity) of the ground inliers' colour is ground that stereo placed too high — a leaf's
    /// disparity carried onto the soil beside it — and labelled other, not plant; 0: no colour test.
    pub ground_colour_sigmas: f64,
    /// Seed of the RANSAC sampling (results are deterministic).
    pub seed: u64,
}

impl Default for SegmentParams {
    fn default() -> Self {
        SegmentParams {
            ground_tolerance: 0.01,
            iterations: 200,
            sample: 3000,
            excess_green: 0.1,
            plant_min_height: 0.004,
            tall_height: 0.03,
            ground_colour_sigmas: 3.0,
            seed: 1,
        }
    }
}

/// Excess green on chromaticity: (2g − r − b) / (r + g + b), 0 for black.
pub fn excess_green(rgb: [u8; 3]) -> f64 {
    let [r, g, b] = rgb.map(|v| v as f64);
    let sum = r + g + b;
    if sum <= 0.0 {
        0.0
    } else {
        (2.0 * g - r - b) / sum
    }
}

/// SplitMix64: small, fast and deterministic, for sampling.
struct SplitMix(u64);

impl SplitMix {
    fn below(&mut self, n: usize) -> usize {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) % n as u64) as usize
    }
}

/// The ground plane of a cloud (None with fewer than 3 points or no plane) and every point's label.
pub fn segment(cloud: &Cloud, params: &SegmentParams) -> (Option<Plane>, Vec<Label>) {
    let n = cloud.len();
    let point = |i: usize| {
        let p = cloud.xyz[i];
        Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64)
    };
    let mut rng = SplitMix(params.seed);
    let sample: Vec<usize> = if n == 0 {
        Vec::new()
    } else {
        (0..params.sample.min(n)).map(|_| rng.below(n)).collect()
    };
    let mut best: Option<(usize, Plane)> = None;
    for _ in 0..if n >= 3 { params.iterations } else { 0 } {
        let Some(plane) = Plane::through(point(rng.below(n)), point(rng.below(n)), point(rng.below(n)))
        else {
            continue;
        };
        let inliers = sample
            .iter()
            .filter(|&&i| plane.height(&cloud.xyz[i]).abs() <= params.ground_tolerance)
            .count();
        if best.is_none_or(|(count, _)| inliers > count) {
            best = Some((inliers, plane));
        }
    }
    // Refine twice: least squares over the inliers of the current plane.
    let plane = best.map(|(_, plane)| plane).and_then(|plane| {
        let plane = plane.refit(cloud, params.ground_tolerance)?;
        plane.refit(cloud, params.ground_tolerance)
    });
    let labels = match plane {
        None => vec![Label::Other; n],
        Some(plane) => {
            let ground_colour = (params.ground_colour_sigmas > 0.0)
                .then(|| GroundColour::of(cloud, &plane, params.ground_tolerance))
                .flatten();
            let ground_like = |rgb: [u8; 3]| {
                ground_colour
                    .as_ref()
                    .is_some_and(|g| g.distance2(rgb) <= params.ground_colour_sigmas.powi(2))
            };
            cloud
                .xyz
                .iter()
                .zip(&cloud.rgb)
                .map(|(p, &rgb)| {
                    let h = plane.height(p);
                    let green = excess_green(rgb) > params.excess_green;
                    if (h > params.plant_min_height && green) || (h > params.tall_height && !ground_like(rgb))
                    {
                        Label::Plant
                    } else if h.abs() <= params.ground_tolerance {
                        Label::Ground
                    } else {
                        Label::Other
                    }
                })
                .collect()
        }
    };
    (plane, labels)
}

/// Chromaticity (r, g) = (R, G) / (R + G + B) of a colour; None for black.
fn chromaticity(rgb: [u8; 3]) -> Option<(f64, f64)> {
    let [r, g, b] = rgb.map(|v| v as f64);
    let sum = r + g + b;
    (sum > 0.0).then(|| (r / sum, g / sum))
}

/// The ground inliers' colour: mean and inverse covariance of their chromaticity.
struct GroundColour {
    mean: (f64, f64),
    inverse: [[f64; 2]; 2],
}

impl GroundColour {
    /// Over an even spread of about 50 000 of the points within `tolerance` of `plane`; None with
    /// fewer than 100 or a degenerate spread.
    fn of(cloud: &Cloud, plane: &Plane, tolerance: f64) -> Option<Self> {
        let stride = (cloud.len() / 50_000).max(1);
        let (mut n, mut s) = (0.0f64, [0.0f64; 5]);
        for (p, &rgb) in cloud.xyz.iter().zip(&cloud.rgb).step_by(stride) {
            if plane.height(p).abs() > tolerance {
                continue;
            }
            let Some((r, g)) = chromaticity(rgb) else { continue };
            n += 1.0;
            for (acc, v) in s.iter_mut().zip([r, g, r * r, r * g, g * g]) {
                *acc += v;
            }
        }
        if n < 100.0 {
            return None;
        }
        let mean = (s[0] / n, s[1] / n);
        let (a, b, c) = (
            s[2] / n - mean.0 * mean.0,
            s[3] / n - mean.0 * mean.1,
            s[4] / n - mean.1 * mean.1,
        );
        let det = a * c - b * b;
        (det > 1e-12).then(|| GroundColour {
            mean,
            inverse: [[c / det, -b / det], [-b / det, a / det]],
        })
    }

    /// Squared Mahalanobis distance of a colour from the ground's (infinite for black).
    fn distance2(&self, rgb: [u8; 3]) -> f64 {
        let Some((r, g)) = chromaticity(rgb) else {
            return f64::INFINITY;
        };
        let (x, y) = (r - self.mean.0, g - self.mean.1);
        let m = &self.inverse;
        x * (m[0][0] * x + m[0][1] * y) + y * (m[1][0] * x + m[1][1] * y)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A tilted brown ground grid 0.6–0.7 m away with a green box standing 5 cm on it.
    fn scene() -> Cloud {
        let mut cloud = Cloud::default();
        let ground = |x: f64, y: f64| 0.6 + 0.2 * y + 0.05 * x;
        for i in 0..100 {
            for j in 0..100 {
                let (x, y) = (-0.2 + 0.004 * i as f64, -0.2 + 0.004 * j as f64);
                let on_box = x.abs() < 0.05 && y.abs() < 0.05;
                // The box top is 5 cm nearer the camera, along the ground's normal.
                let n = Vector3::new(0.05, 0.2, -1.0).normalize();
                let p = Vector3::new(x, y, ground(x, y)) + if on_box { n * 0.05 } else { Vector3::zeros() };
                cloud.xyz.push([p.x as f32, p.y as f32, p.z as f32]);
                cloud.rgb.push(if on_box { [40, 160, 50] } else { [120, 90, 60] });
                cloud.pixel.push(cloud.pixel.len() as u32);
            }
        }
        cloud
    }

    #[test]
    fn finds_the_ground_and_the_green_plant() {
        let cloud = scene();
        let (plane, labels) = segment(&cloud, &SegmentParams::default());
        let plane = plane.unwrap();
        let expected = Vector3::new(0.05, 0.2, -1.0).normalize();
        assert!((plane.normal - expected).norm() < 1e-4, "{:?}", plane.normal);
        let plants = labels.iter().filter(|l| **l == Label::Plant).count();
        let on_box = cloud.rgb.iter().filter(|c| c[1] == 160).count();
        assert_eq!(plants, on_box);
        assert_eq!(
            labels.iter().filter(|l| **l == Label::Ground).count(),
            cloud.len() - on_box
        );
        for (i, l) in labels.iter().enumerate() {
            if *l == Label::Plant {
                assert!((plane.height(&cloud.xyz[i]) - 0.05).abs() < 1e-4);
            }
        }
    }

    #[test]
    fn tall_points_with_the_grounds_colour_are_not_plant() {
        // Soil of varied brown; the box's top half red (a fruit), half soil-coloured (the ground
        // placed at a leaf's height by stereo).
        let mut cloud = scene();
        let mut state = 7u32;
        let mut jitter = || {
            state = state.wrapping_mul(1_103_515_245).wrapping_add(12_345);
            ((state >> 16) % 21) as i32 - 10
        };
        let on_box: Vec<bool> = cloud.rgb.iter().map(|c| c[1] == 160).collect();
        for (i, c) in cloud.rgb.iter_mut().enumerate() {
            let brown = [120 + jitter(), 90 + jitter(), 60 + jitter()].map(|v| v as u8);
            *c = match (on_box[i], cloud.xyz[i][0] < 0.0) {
                (false, _) => brown,
                (true, true) => [200, 60, 40],
                (true, false) => brown,
            };
        }
        let red = |i: usize| cloud.rgb[i] == [200, 60, 40];
        let (_, labels) = segment(&cloud, &SegmentParams::default());
        let (mut soil, mut soil_other) = (0, 0);
        for (i, l) in labels.iter().enumerate().filter(|(i, _)| on_box[*i]) {
            if red(i) {
                assert_eq!(*l, Label::Plant, "point {i} {:?}", cloud.rgb[i]);
            } else {
                soil += 1;
                soil_other += (*l == Label::Other) as usize;
            }
        }
        // 3σ of a two-dimensional spread: about 1 % of the soil's own colours lie beyond.
        assert!(
            soil > 200 && soil_other as f64 >= 0.97 * soil as f64,
            "{soil_other} of {soil}"
        );
        // Without the colour test every tall point is plant.
        let (_, labels) = segment(
            &cloud,
            &SegmentParams {
                ground_colour_sigmas: 0.0,
                ..SegmentParams::default()
            },
        );
        assert!((0..cloud.len()).all(|i| (labels[i] == Label::Plant) == on_box[i]));
    }

    #[test]
    fn too_few_points_give_no_plane() {
        let mut cloud = scene();
        cloud.xyz.truncate(2);
        cloud.rgb.truncate(2);
        let (plane, labels) = segment(&cloud, &SegmentParams::default());
        assert!(plane.is_none());
        assert_eq!(labels, vec![Label::Other; 2]);
        assert_eq!(excess_green([0, 0, 0]), 0.0);
        assert!((excess_green([0, 255, 0]) - 2.0).abs() < 1e-12);
    }
}
