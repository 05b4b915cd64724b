//! Triangle meshes of the scene: positions, smooth normals and texture coordinates per vertex, a material
//! per triangle, and builders for the shapes plants are made of (parametric sheets and tubes).

use nalgebra::Vector3;

/// What a triangle is made of; it decides the colour and the ground-truth label.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Material {
    Soil,
    Pot,
    /// A leaf blade; the index varies its shade.
    Leaf(u16),
    Stem,
    /// The printed chessboard of a calibration scene: black and white squares in board coordinates.
    Board,
}

/// Per-pixel classes of the ground-truth label image.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Label {
    Nothing = 0,
    Ground = 1,
    Plant = 2,
    Pot = 3,
    Board = 4,
}

impl Material {
    pub fn label(self) -> Label {
        match self {
            Material::Soil => Label::Ground,
            Material::Pot => Label::Pot,
            Material::Leaf(_) | Material::Stem => Label::Plant,
            Material::Board => Label::Board,
        }
    }
}

/// An indexed triangle mesh.
#[derive(Debug, Clone, Default)]
pub struct Mesh {
    pub positions: Vec<Vector3<f64>>,
    pub normals: Vec<Vector3<f64>>,
    pub uvs: Vec<[f32; 2]>,
    /// Where the vertex was when built (plant or ground frame): solid textures follow the object as it moves.
    pub tex_pos: Vec<[f32; 3]>,
    pub triangles: Vec<[u32; 3]>,
    pub materials: Vec<Material>,
}

impl Mesh {
    /// Adds an `nu × nv` grid of quads whose vertices are `f(u, v)` for u, v in [0, 1] (position, uv);
    /// normals are averaged from the grid's own triangles.
    pub fn add_sheet(
        &mut self,
        material: Material,
        nu: usize,
        nv: usize,
        f: impl Fn(f64, f64) -> (Vector3<f64>, [f32; 2]),
    ) {
        let base = self.positions.len() as u32;
        for j in 0..=nv {
            for i in 0..=nu {
                let (p, uv) = f(i as f64 / nu as f64, j as f64 / nv as f64);
                self.positions.push(p);
                self.tex_pos.push([p.x as f32, p.y as f32, p.z as f32]);
                self.uvs.push(uv);
                self.normals.push(Vector3::zeros());
            }
        }
        let idx = |i: usize, j: usize| base + (j * (nu + 1) + i) as u32;
        for j in 0..nv {
            for i in 0..nu {
                for tri in [
                    [idx(i, j), idx(i + 1, j), idx(i + 1, j + 1)],
                    [idx(i, j), idx(i + 1, j + 1), idx(i, j + 1)],
                ] {
                    let [a, b, c] = tri.map(|k| self.positions[k as usize]);
                    let n = (b - a).cross(&(c - a));
                    for k in tri {
                        self.normals[k as usize] += n;
                    }
                    self.triangles.push(tri);
                    self.materials.push(material);
                }
            }
        }
        for n in &mut self.normals[base as usize..] {
            *n = n.try_normalize(1e-18).unwrap_or_else(Vector3::z);
        }
    }

    /// Adds a tube of `radius(t)` around the curve `centre(t)`, t in [0, 1], with `rings` × `sides` quads.
    pub fn add_tube(
        &mut self,
        material: Material,
        rings: usize,
        sides: usize,
        centre: impl Fn(f64) -> Vector3<f64>,
        radius: impl Fn(f64) -> f64,
    ) {
        let frame = |t: f64| {
            let dt = 1e-3;
            let tangent = (centre((t + dt).min(1.0)) - centre((t - dt).max(0.0))).normalize();
            let helper = if tangent.z.abs() < 0.9 {
                Vector3::z()
            } else {
                Vector3::x()
            };
            let a = tangent.cross(&helper).normalize();
            (a, tangent.cross(&a))
        };
        self.add_sheet(material, sides, rings, |s, t| {
            let (a, b) = frame(t);
            let angle = s * std::f64::consts::TAU;
            let p = centre(t) + (a * angle.cos() + b * angle.sin()) * radius(t);
            (p, [s as f32, t as f32])
        });
    }

    /// Appends another mesh.
    pub fn append(&mut self, other: &Mesh) {
        let base = self.positions.len() as u32;
        self.positions.extend_from_slice(&other.positions);
        self.normals.extend_from_slice(&other.normals);
        self.uvs.extend_from_slice(&other.uvs);
        self.tex_pos.extend_from_slice(&other.tex_pos);
        self.triangles
            .extend(other.triangles.iter().map(|t| t.map(|k| k + base)));
        self.materials.extend_from_slice(&other.materials);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sheet_counts_and_normals() {
        let mut m = Mesh::default();
        m.add_sheet(Material::Soil, 4, 3, |u, v| {
            (Vector3::new(u, v, 0.0), [u as f32, v as f32])
        });
        assert_eq!(m.positions.len(), 20);
        assert_eq!(m.triangles.len(), 24);
        assert!(m.normals.iter().all(|n| (n - Vector3::z()).norm() < 1e-12));
        let mut tube = Mesh::default();
        tube.add_tube(Material::Stem, 4, 6, |t| Vector3::new(0.0, 0.0, t), |_| 0.01);
        assert!(tube
            .positions
            .iter()
            .all(|p| ((p.x * p.x + p.y * p.y).sqrt() - 0.01).abs() < 1e-9));
        m.append(&tube);
        assert_eq!(m.triangles.len(), 24 + 48);
        assert!(m
            .triangles
            .iter()
            .all(|t| t.iter().all(|&k| (k as usize) < m.positions.len())));
    }
}
