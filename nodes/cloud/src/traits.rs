//! Per-frame plant traits from a labelled cloud: height above the ground plane (a high quantile, robust
//! to stray points), projected canopy area on a grid, convex-hull footprint, and the plant point count.

use std::collections::HashSet;

use nalgebra::Vector3;

use crate::{Cloud, Label, Plane};

/// Traits of the plant in one frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Traits {
    /// Height (m) of the plant's top above the ground plane.
    pub plant_height: f64,
    /// Area (m²) of the ground covered by the plant seen from above (occupied grid cells).
    pub canopy_area: f64,
    /// Area (m²) of the convex hull of the plant's projection on the ground.
    pub footprint_area: f64,
    pub plant_points: usize,
}

/// Grid cell (m) for the canopy area and the quantile taken as the top.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TraitParams {
    pub cell: f64,
    pub height_quantile: f64,
}

impl Default for TraitParams {
    fn default() -> Self {
        TraitParams {
            cell: 0.002,
            height_quantile: 0.999,
        }
    }
}

/// Twice the signed area of the triangle o, a, b.
fn cross(o: (f64, f64), a: (f64, f64), b: (f64, f64)) -> f64 {
    (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
}

/// Area of the convex hull of 2-D points (Andrew's monotone chain).
pub fn convex_hull_area(points: &mut [(f64, f64)]) -> f64 {
    if points.len() < 3 {
        return 0.0;
    }
    points.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    let mut hull: Vec<(f64, f64)> = Vec::with_capacity(points.len() + 1);
    for pass in 0..2 {
        let start = hull.len();
        let ordered: Box<dyn Iterator<Item = &(f64, f64)>> = if pass == 0 {
            Box::new(points.iter())
        } else {
            Box::new(points.iter().rev())
        };
        for &p in ordered {
            while hull.len() >= start + 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0 {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    let n = hull.len();
    (0..n)
        .map(|i| {
            let (a, b) = (hull[i], hull[(i + 1) % n]);
            a.0 * b.1 - b.0 * a.1
        })
        .sum::<f64>()
        .abs()
        / 2.0
}

/// The plant's traits; zero when there is no ground plane or no plant point.
pub fn plant_traits(cloud: &Cloud, labels: &[Label], ground: Option<&Plane>, params: &TraitParams) -> Traits {
    let Some(plane) = ground else {
        return Traits::default();
    };
    // An orthonormal basis of the plane for projecting.
    let n = plane.normal;
    let helper = if n.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
    let e1 = n.cross(&helper).normalize();
    let e2 = n.cross(&e1);
    let mut heights = Vec::new();
    let mut projected = Vec::new();
    let mut cells = HashSet::new();
    for (p, _) in cloud.xyz.iter().zip(labels).filter(|(_, l)| **l == Label::Plant) {
        heights.push(plane.height(p));
        let v = Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64);
        let (a, b) = (v.dot(&e1), v.dot(&e2));
        projected.push((a, b));
        cells.insert(((a / params.cell).floor() as i64, (b / params.cell).floor() as i64));
    }
    if heights.is_empty() {
        return Traits::default();
    }
    heights.sort_by(f64::total_cmp);
    let top = heights[((heights.len() - 1) as f64 * params.height_quantile.clamp(0.0, 1.0)).round() as usize];
    Traits {
        plant_height: top,
        canopy_area: cells.len() as f64 * params.cell * params.cell,
        footprint_area: convex_hull_area(&mut projected),
        plant_points: heights.len(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hull_of_a_square_with_inner_points() {
        let mut pts = vec![(0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0), (1.0, 1.0), (0.5, 1.5), (1.0, 0.0)];
        assert!((convex_hull_area(&mut pts) - 4.0).abs() < 1e-12);
        assert_eq!(convex_hull_area(&mut [(0.0, 0.0), (1.0, 1.0)]), 0.0);
    }

    #[test]
    fn a_plant_square_on_flat_ground() {
        // Ground z = 0.5 facing the camera; a 4 cm × 4 cm green square 3 cm above it, 1 mm spacing.
        let plane = Plane {
            normal: Vector3::new(0.0, 0.0, -1.0),
            offset: 0.5,
        };
        let mut cloud = Cloud::default();
        let mut labels = Vec::new();
        for i in 0..40 {
            for j in 0..40 {
                cloud.xyz.push([i as f32 * 0.001, j as f32 * 0.001, 0.47]);
                labels.push(Label::Plant);
            }
        }
        cloud.xyz.push([0.0, 0.0, 0.5]);
        labels.push(Label::Ground);
        let t = plant_traits(&cloud, &labels, Some(&plane), &TraitParams::default());
        assert!((t.plant_height - 0.03).abs() < 1e-6, "{t:?}");
        assert_eq!(t.plant_points, 1600);
        assert!((t.footprint_area - 0.039 * 0.039).abs() < 1e-9, "{t:?}");
        // 1 mm spacing over 2 mm cells: 20 × 20 cells (±1 row where a cell boundary falls on a point).
        assert!((t.canopy_area / 4e-6 - 400.0).abs() <= 41.0, "{t:?}");
        assert_eq!(plant_traits(&cloud, &labels, None, &TraitParams::default()), Traits::default());
    }
}
