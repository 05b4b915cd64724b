//! The four plant presets, built in a plant frame (x, y on the ground, z up from the base) out of curved,
//! cupped leaf sheets and tube stems, then scaled to the requested height.

use std::f64::consts::PI;

use nalgebra::Vector3;

use crate::config::PlantKind;
use crate::mesh::{Material, Mesh};
use crate::rng::Rng;

/// Outline of a leaf blade: half-width along the midrib, u from base (0) to tip (1).
#[derive(Debug, Clone, Copy)]
enum Outline {
    /// Broad, widest in the lower half (spinach).
    Ovate,
    /// Pointed at both ends (pepper).
    Elliptic,
    /// Small with serrated edges (tomato leaflets).
    Leaflet,
    /// Broad with lobes (pumpkin).
    Lobed,
}

impl Outline {
    fn half_width(self, u: f64) -> f64 {
        match self {
            Outline::Ovate => (PI * u.powf(0.75)).sin().max(0.0).powf(0.75),
            Outline::Elliptic => (PI * u).sin(),
            Outline::Leaflet => (PI * u).sin().powf(0.9) * (1.0 - 0.08 * (26.0 * u).sin().abs()),
            Outline::Lobed => {
                (PI * u.powf(0.6)).sin().max(0.0).powf(0.6)
                    * (1.0 - 0.22 * (0.5 + 0.5 * (6.0 * PI * u).cos()))
            }
        }
    }
}

/// One leaf blade: attachment, orientation and shape.
#[derive(Debug, Clone, Copy)]
struct Leaf {
    base: Vector3<f64>,
    azimuth: f64,
    elevation: f64,
    length: f64,
    width: f64,
    /// Downward bend of the tip, as a fraction of the length.
    droop: f64,
    /// Upward curl of the edges, as a fraction of the width.
    cup: f64,
    outline: Outline,
    index: u16,
}

fn add_leaf(mesh: &mut Mesh, leaf: Leaf) {
    let (ca, sa, ce, se) = (
        leaf.azimuth.cos(),
        leaf.azimuth.sin(),
        leaf.elevation.cos(),
        leaf.elevation.sin(),
    );
    let along = Vector3::new(ca * ce, sa * ce, se);
    let side = Vector3::new(-sa, ca, 0.0);
    let up = along.cross(&side);
    let first = mesh.positions.len();
    mesh.add_sheet(Material::Leaf(leaf.index), 16, 8, |u, s| {
        let v = 2.0 * s - 1.0;
        let half = leaf.width * 0.5 * leaf.outline.half_width(u);
        let across = v * half;
        let p = leaf.base + along * (leaf.length * u) + side * across
            - up * (leaf.droop * leaf.length * u * u)
            + up * (leaf.cup * across * across / leaf.width.max(1e-6));
        // Texture coordinates: u along the midrib, v across (−1..1) — the leaf shader draws veins from them.
        (p, [u as f32, v as f32])
    });
    // Solid-texture coordinates in the blade's own surface (metres), offset per leaf: no stretching on
    // steep blades, and no two leaves share a pattern.
    let offset = leaf.index as f32 * 0.0473;
    for k in first..mesh.positions.len() {
        let [u, v] = mesh.uvs[k];
        mesh.tex_pos[k] = [
            u * leaf.length as f32 + offset,
            v * leaf.width as f32 * 0.5 + 2.0 * offset,
            0.0,
        ];
    }
}

fn add_stem(mesh: &mut Mesh, from: Vector3<f64>, to: Vector3<f64>, bow: Vector3<f64>, radius: f64) {
    mesh.add_tube(
        Material::Stem,
        6,
        6,
        |t| from + (to - from) * t + bow * (4.0 * t * (1.0 - t)),
        |t| radius * (1.0 - 0.35 * t),
    );
}

/// Builds the plant of `kind`, `height` tall above its base at the origin.
pub fn build(kind: PlantKind, height: f64, rng: &mut Rng) -> Mesh {
    let mut mesh = Mesh::default();
    let mut index = 0u16;
    let mut next = || {
        index += 1;
        index
    };
    match kind {
        PlantKind::Spinach => {
            let n = 9 + (rng.f64() * 4.0) as usize;
            for k in 0..n {
                let azimuth = k as f64 * 2.0 * PI / n as f64 + rng.range(-0.25, 0.25);
                let elevation = rng.range(0.45, 1.0);
                let length = rng.range(0.09, 0.13);
                let petiole = rng.range(0.02, 0.035);
                let dir = Vector3::new(
                    azimuth.cos() * elevation.cos(),
                    azimuth.sin() * elevation.cos(),
                    elevation.sin(),
                );
                let start = Vector3::new(0.0, 0.0, 0.005);
                add_stem(&mut mesh, start, start + dir * petiole, Vector3::zeros(), 0.0025);
                add_leaf(
                    &mut mesh,
                    Leaf {
                        base: start + dir * petiole,
                        azimuth,
                        elevation: elevation * 0.7,
                        length,
                        width: length * rng.range(0.5, 0.65),
                        droop: rng.range(0.15, 0.35),
                        cup: rng.range(0.1, 0.3),
                        outline: Outline::Ovate,
                        index: next(),
                    },
                );
            }
        }
        PlantKind::Tomato => {
            let top = Vector3::new(rng.range(-0.01, 0.01), rng.range(-0.01, 0.01), 0.16);
            add_stem(
                &mut mesh,
                Vector3::zeros(),
                top,
                Vector3::new(0.01, 0.0, 0.0),
                0.005,
            );
            let n = 5;
            for k in 0..n {
                let t = 0.3 + 0.6 * k as f64 / (n - 1) as f64;
                let attach = top * t + Vector3::new(0.01, 0.0, 0.0) * (4.0 * t * (1.0 - t));
                let azimuth = k as f64 * 2.4 + rng.range(-0.3, 0.3);
                let elevation = rng.range(0.15, 0.5);
                let rachis = rng.range(0.08, 0.11);
                let dir = Vector3::new(
                    azimuth.cos() * elevation.cos(),
                    azimuth.sin() * elevation.cos(),
                    elevation.sin(),
                );
                add_stem(
                    &mut mesh,
                    attach,
                    attach + dir * rachis,
                    Vector3::new(0.0, 0.0, -0.008),
                    0.002,
                );
                for pair in 0..3 {
                    let along = attach + dir * (rachis * (0.35 + 0.25 * pair as f64));
                    for side in [-1.0, 1.0] {
                        add_leaf(
                            &mut mesh,
                            Leaf {
                                base: along,
                                azimuth: azimuth + side * rng.range(0.9, 1.3),
                                elevation: rng.range(-0.1, 0.3),
                                length: rng.range(0.03, 0.045),
                                width: rng.range(0.015, 0.022),
                                droop: rng.range(0.1, 0.3),
                                cup: 0.15,
                                outline: Outline::Leaflet,
                                index: next(),
                            },
                        );
                    }
                }
                add_leaf(
                    &mut mesh,
                    Leaf {
                        base: attach + dir * rachis,
                        azimuth,
                        elevation: elevation * 0.5,
                        length: rng.range(0.035, 0.05),
                        width: 0.022,
                        droop: 0.2,
                        cup: 0.15,
                        outline: Outline::Leaflet,
                        index: next(),
                    },
                );
            }
        }
        PlantKind::Pepper => {
            let top = Vector3::new(rng.range(-0.01, 0.01), rng.range(-0.01, 0.01), 0.15);
            add_stem(
                &mut mesh,
                Vector3::zeros(),
                top,
                Vector3::new(0.0, 0.008, 0.0),
                0.004,
            );
            let n = 10;
            for k in 0..n {
                let t = 0.2 + 0.8 * k as f64 / (n - 1) as f64;
                let attach = top * t;
                let azimuth = k as f64 * PI * 0.9 + rng.range(-0.3, 0.3);
                let length = rng.range(0.06, 0.09) * (1.1 - 0.3 * t);
                add_leaf(
                    &mut mesh,
                    Leaf {
                        base: attach,
                        azimuth,
                        elevation: rng.range(0.1, 0.6),
                        length,
                        width: length * rng.range(0.4, 0.5),
                        droop: rng.range(0.2, 0.4),
                        cup: 0.1,
                        outline: Outline::Elliptic,
                        index: next(),
                    },
                );
            }
        }
        PlantKind::Pumpkin => {
            let n = 4 + (rng.f64() * 2.0) as usize;
            for k in 0..n {
                let azimuth = k as f64 * 2.0 * PI / n as f64 + rng.range(-0.3, 0.3);
                let reach = rng.range(0.03, 0.06);
                let rise = rng.range(0.08, 0.12);
                let end = Vector3::new(azimuth.cos() * reach, azimuth.sin() * reach, rise);
                add_stem(
                    &mut mesh,
                    Vector3::zeros(),
                    end,
                    Vector3::new(0.0, 0.0, 0.01),
                    0.004,
                );
                let length = rng.range(0.12, 0.16);
                add_leaf(
                    &mut mesh,
                    Leaf {
                        base: end,
                        azimuth,
                        elevation: rng.range(0.05, 0.3),
                        length,
                        width: length * rng.range(0.9, 1.05),
                        droop: rng.range(0.15, 0.3),
                        cup: rng.range(0.05, 0.15),
                        outline: Outline::Lobed,
                        index: next(),
                    },
                );
            }
        }
    }
    // Stretch vertically to the requested height (the footprint keeps its size), fixing the normals.
    let tallest = mesh
        .positions
        .iter()
        .map(|p| p.z)
        .fold(f64::MIN, f64::max)
        .max(1e-6);
    let scale = height / tallest;
    for (p, n) in mesh.positions.iter_mut().zip(mesh.normals.iter_mut()) {
        p.z *= scale;
        *n = Vector3::new(n.x, n.y, n.z / scale).normalize();
    }
    for t in &mut mesh.tex_pos {
        t[2] *= scale as f32;
    }
    mesh
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_preset_has_the_requested_height_and_leaves() {
        for kind in PlantKind::ALL {
            let mesh = build(kind, 0.17, &mut Rng::new(5));
            let top = mesh.positions.iter().map(|p| p.z).fold(f64::MIN, f64::max);
            assert!((top - 0.17).abs() < 1e-12, "{kind:?}: {top}");
            let leaves = mesh
                .materials
                .iter()
                .filter(|m| matches!(m, Material::Leaf(_)))
                .count();
            assert!(leaves > 500, "{kind:?}: {leaves} leaf triangles");
            let spread = mesh.positions.iter().map(|p| p.x.hypot(p.y)).fold(0.0, f64::max);
            assert!((0.05..0.35).contains(&spread), "{kind:?}: spread {spread}");
        }
    }
}
