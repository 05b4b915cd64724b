//! Per-frame plant traits from a labelled cloud: height above the ground plane (a high quantile, robust
//! to stray points), projected canopy area on a grid, convex-hull footprint, and the plant point count.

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

/// Area of the convex hull of 2-D points (Andrew's monotone chain). Points strictly inside the octagon
/// of the eight extreme points (min/max of x, y, x + y, x − y) cannot be on the hull and are dropped
/// first, so only a thin rim of a dense blob is sorted.
pub fn convex_hull_area(points: &mut Vec<(f64, f64)>) -> f64 {
    if points.len() < 3 {
        return 0.0;
    }
    // Counter-clockwise from the leftmost point: the points of least x, x + y, y, y − x, then of most.
    let keys = |p: &(f64, f64)| [p.0, p.0 + p.1, p.1, p.1 - p.0];
    let mut extremes = [(points[0], keys(&points[0])); 8];
    for p in points.iter() {
        let k = keys(p);
        for j in 0..4 {
            if k[j] < extremes[j].1[j] {
                extremes[j] = (*p, k);
            }
            if k[j] > extremes[j + 4].1[j] {
                extremes[j + 4] = (*p, k);
            }
        }
    }
    let mut octagon: Vec<(f64, f64)> = Vec::with_capacity(8);
    for (p, _) in extremes {
        if octagon.last() != Some(&p) && octagon.first() != Some(&p) {
            octagon.push(p);
        }
    }
    if octagon.len() >= 3
        && (0..octagon.len()).all(|i| {
            cross(
                octagon[i],
                octagon[(i + 1) % octagon.len()],
                octagon[(i + 2) % octagon.len()],
            ) >= 0.0
        })
    {
        let inside = |p: &(f64, f64)| {
            (0..octagon.len()).all(|i| cross(octagon[i], octagon[(i + 1) % octagon.len()], *p) > 0.0)
        };
        points.retain(|p| !inside(p));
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
    let helper = if n.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let e1 = n.cross(&helper).normalize();
    let e2 = n.cross(&e1);
    let mut heights = Vec::new();
    let mut projected = Vec::new();
    for (p, _) in cloud.xyz.iter().zip(labels).filter(|(_, l)| **l == Label::Plant) {
        heights.push(plane.height(p));
        let v = Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64);
        projected.push((v.dot(&e1), v.dot(&e2)));
    }
    if heights.is_empty() {
        return Traits::default();
    }
    let rank = ((heights.len() - 1) as f64 * params.height_quantile.clamp(0.0, 1.0)).round() as usize;
    let (_, top, _) = heights.select_nth_unstable_by(rank, f64::total_cmp);
    let top = *top;
    // Occupied cells of a grid over the projection, as a sorted list of cells: a few far outliers (or
    // absurd geometry) must not allocate the whole bounding box's grid (found by fuzzing: cols × rows
    // overflowed).
    let (lo_a, lo_b) = projected
        .iter()
        .fold((f64::MAX, f64::MAX), |(a, b), p| (a.min(p.0), b.min(p.1)));
    let mut occupied: Vec<(i64, i64)> = projected
        .iter()
        .map(|p| {
            (
                ((p.0 - lo_a) / params.cell).floor() as i64,
                ((p.1 - lo_b) / params.cell).floor() as i64,
            )
        })
        .collect();
    occupied.sort_unstable();
    occupied.dedup();
    let canopy_cells = occupied.len();
    Traits {
        plant_height: top,
        canopy_area: canopy_cells as f64 * params.cell * params.cell,
        footprint_area: convex_hull_area(&mut projected),
        plant_points: heights.len(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hull_of_a_square_with_inner_points() {
        let mut pts = vec![
            (0.0, 0.0),
            (2.0, 0.0),
            (2.0, 2.0),
            (0.0, 2.0),
            (1.0, 1.0),
            (0.5, 1.5),
            (1.0, 0.0),
        ];
        assert!((convex_hull_area(&mut pts) - 4.0).abs() < 1e-12);
        assert_eq!(convex_hull_area(&mut vec![(0.0, 0.0), (1.0, 1.0)]), 0.0);
        // A dense disc of radius 1: the interior is dropped before sorting, the area stays the hull's.
        let mut disc: Vec<(f64, f64)> = (0..20_000)
            .map(|i| {
                let (r, a) = (
                    (i % 100) as f64 / 99.0,
                    i as f64 * 0.618_034 * std::f64::consts::TAU,
                );
                (r * a.cos(), r * a.sin())
            })
            .collect();
        let mut rim: Vec<(f64, f64)> = disc.iter().copied().filter(|p| p.0.hypot(p.1) > 0.999).collect();
        let area = convex_hull_area(&mut disc);
        assert!(disc.len() < 20_000 / 10, "{} kept", disc.len());
        assert!((area - convex_hull_area(&mut rim)).abs() < 1e-12, "{area}");
        assert!((area - std::f64::consts::PI).abs() < 0.01, "{area}");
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
        assert_eq!(
            plant_traits(&cloud, &labels, None, &TraitParams::default()),
            Traits::default()
        );
    }

    #[test]
    fn far_apart_plant_points_count_their_cells_without_a_grid_of_the_whole_box() {
        // Found by fuzzing (fuzz/ cdr_disparity_image): points 10⁸ m apart made a bounding-box grid of
        // 10²² cells (cols × rows overflowed).
        let plane = Plane {
            normal: Vector3::new(0.0, 0.0, -1.0),
            offset: 0.5,
        };
        let cloud = Cloud {
            xyz: vec![
                [0.0, 0.0, 0.47],
                [1e8, -1e8, 0.47],
                [1e8, -1e8, 0.47],
                [f32::MAX, 0.0, 0.4],
            ],
            ..Default::default()
        };
        let labels = vec![Label::Plant; 4];
        let t = plant_traits(&cloud, &labels, Some(&plane), &TraitParams::default());
        assert_eq!(t.plant_points, 4);
        assert!((t.canopy_area / 4e-6 - 3.0).abs() < 1e-9, "three cells: {t:?}");
    }
}
