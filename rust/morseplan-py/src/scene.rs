//! Scene and robot construction from Python: builders that take shapes one at a time (numpy in)
//! and freeze into immutable, shareable core objects.

use crate::convert::{iso_from, iso_to_matrix, mesh_arrays, vec3};
use crate::errors::{field_error, guard, IntoPyResult};
use morseplan_core::collision::World;
use morseplan_core::geometry::{Iso, MeshModel, Piece};
use morseplan_core::robot::{BaseKind, Joint, JointKind, Link, Mimic, RobotModel};
use morseplan_core::ErrorKind;
use nalgebra::{Point3, Unit};
use numpy::{PyArrayMethods, PyReadonlyArray2};
use parry3d_f64::bounding_volume::Aabb;
use pyo3::prelude::*;
use std::sync::Arc;

fn primitive(py: Python<'_>, kind: ErrorKind, field: &str, shape: &str, dims: &[f64], pose: Iso) -> PyResult<Piece> {
    let need = |n: usize| -> PyResult<()> {
        if dims.len() != n {
            return Err(field_error(py, kind, &format!("{field}.dims"), format!("{dims:?}"), &format!("a {shape} takes {n} dimensions")));
        }
        Ok(())
    };
    let piece = match shape {
        "box" => {
            need(3)?;
            Piece::cuboid(vec3(py, kind, field, dims)? * 0.5, pose)
        }
        "sphere" => {
            need(1)?;
            Piece::ball(dims[0], pose)
        }
        "cylinder" => {
            need(2)?;
            Piece::cylinder(dims[0], dims[1] * 0.5, pose)
        }
        "capsule" => {
            need(2)?;
            Piece::capsule(dims[0], dims[1] * 0.5, pose)
        }
        _ => return Err(field_error(py, kind, &format!("{field}.shape"), shape, "unknown shape (valid: box, sphere, cylinder, capsule, mesh)")),
    };
    piece.map_err(|mut e| {
        e.kind = kind;
        e.field = format!("{field}.{}", e.field);
        crate::errors::to_py(py, e)
    })
}

/// Collects static obstacles; `build()` freezes them into a `SceneCore` (once: a builder that
/// has built refuses further use with SceneError rather than build an empty scene).
#[pyclass(module = "morseplan._core")]
pub struct SceneBuilder {
    bounds: Aabb,
    obstacles: Vec<(String, Iso, Vec<Piece>)>,
    built: bool,
}

#[pymethods]
impl SceneBuilder {
    #[new]
    fn new(py: Python<'_>, lower: Vec<f64>, upper: Vec<f64>) -> PyResult<Self> {
        let lo = vec3(py, ErrorKind::Scene, "bounds.lower", &lower)?;
        let hi = vec3(py, ErrorKind::Scene, "bounds.upper", &upper)?;
        if (0..3).any(|k| lo[k] > hi[k]) {
            return Err(field_error(py, ErrorKind::Scene, "bounds", format!("{lower:?} .. {upper:?}"), "lower must be <= upper on every axis"));
        }
        Ok(SceneBuilder { bounds: Aabb::new(Point3::from(lo), Point3::from(hi)), obstacles: Vec::new(), built: false })
    }

    /// Add a primitive obstacle: shape in {box (size x, y, z), sphere (r), cylinder (r, length),
    /// capsule (r, length)}; cylinders and capsules run along the local z axis.
    fn add_primitive(&mut self, py: Python<'_>, name: String, shape: &str, dims: Vec<f64>, pose: PyReadonlyArray2<f64>) -> PyResult<()> {
        self.unbuilt(py)?;
        let field = format!("obstacle '{name}'");
        let iso = iso_from(py, ErrorKind::Scene, &format!("{field}.pose"), &pose)?;
        let piece = primitive(py, ErrorKind::Scene, &field, shape, &dims, Iso::identity())?;
        self.obstacles.push((name, iso, vec![piece]));
        Ok(())
    }

    fn add_mesh(
        &mut self,
        py: Python<'_>,
        name: String,
        vertices: PyReadonlyArray2<f64>,
        faces: PyReadonlyArray2<i64>,
        pose: PyReadonlyArray2<f64>,
    ) -> PyResult<()> {
        self.unbuilt(py)?;
        let field = format!("obstacle '{name}'");
        let iso = iso_from(py, ErrorKind::Scene, &format!("{field}.pose"), &pose)?;
        let (v, f) = mesh_arrays(py, ErrorKind::Scene, &field, &vertices, &faces)?;
        let pieces = guard(py, || Piece::from_mesh(&field, &v, &f, Iso::identity()).py(py))?;
        self.obstacles.push((name, iso, pieces));
        Ok(())
    }

    fn build(&mut self, py: Python<'_>) -> PyResult<SceneCore> {
        self.unbuilt(py)?;
        self.built = true;
        let obstacles = std::mem::take(&mut self.obstacles);
        let count = obstacles.len();
        let world = Arc::new(World::new(self.bounds, obstacles));
        Ok(SceneCore { obstacle_fingerprint: world.obstacles_fingerprint(), world, count })
    }
}

impl SceneBuilder {
    fn unbuilt(&self, py: Python<'_>) -> PyResult<()> {
        if self.built {
            return Err(field_error(
                py,
                ErrorKind::Scene,
                "SceneBuilder",
                "already built",
                "build() was called: a builder builds one scene; start a new SceneBuilder",
            ));
        }
        Ok(())
    }
}

#[pyclass(module = "morseplan._core", frozen)]
pub struct SceneCore {
    pub world: Arc<World>,
    count: usize,
    /// Hash of the static obstacles (not of the bounds: a scene narrowed to where moving
    /// bodies may go is the same scene).
    pub obstacle_fingerprint: u64,
}

#[pymethods]
impl SceneCore {
    #[getter]
    fn num_obstacles(&self) -> usize {
        self.count
    }
    /// Solid pieces after mesh import (components, boxes, convex hulls, hollow-mesh solids).
    #[getter]
    fn num_pieces(&self) -> usize {
        self.world.pieces.len()
    }
    /// Kinds of the pieces: "box", "sphere", "cylinder", "capsule", "convex" or "mesh".
    fn piece_kinds(&self) -> Vec<&'static str> {
        self.world.pieces.iter().map(|p| solid_kind(&p.solid)).collect()
    }
    /// Hash of the static obstacles only (not the bounds: moving bodies confined to narrower
    /// bounds move among the same obstacles); what planners compare with moving obstacles.
    #[getter]
    fn obstacle_fingerprint(&self) -> u64 {
        self.obstacle_fingerprint
    }
    /// Fingerprint of the static world (every shape, pose and the bounds; see docs/formats.md).
    fn fingerprint(&self) -> u64 {
        self.world.fingerprint()
    }
    #[getter]
    fn bounds(&self) -> ([f64; 3], [f64; 3]) {
        let b = &self.world.bounds;
        ([b.mins.x, b.mins.y, b.mins.z], [b.maxs.x, b.maxs.y, b.maxs.z])
    }
}

pub fn solid_kind(s: &morseplan_core::geometry::Solid) -> &'static str {
    use morseplan_core::geometry::Solid::*;
    match s {
        Cuboid(_) => "box",
        Ball(_) => "sphere",
        Cylinder(_) => "cylinder",
        Capsule(_) => "capsule",
        Convex(_) => "convex",
        Mesh(_) => "mesh",
    }
}

struct PendingJoint {
    name: String,
    parent: usize,
    child: usize,
    kind: JointKind,
    origin: Iso,
    axis: Unit<nalgebra::Vector3<f64>>,
    post: Iso,
    lower: f64,
    upper: f64,
    /// (name of the joint followed, multiplier, offset).
    mimic: Option<(String, f64, f64)>,
    locked: bool,
}

/// Collects links, geometry and joints; `build()` checks the tree and freezes a `RobotCore`.
#[pyclass(module = "morseplan._core")]
pub struct RobotBuilder {
    name: String,
    base: BaseKind,
    base_pose: Iso,
    /// Per link: its name, pieces and how far the pieces reach past the meshes given.
    links: Vec<(String, Vec<Piece>, f64)>,
    joints: Vec<PendingJoint>,
    ignore: Vec<(usize, usize)>,
    built: bool,
}

#[pymethods]
impl RobotBuilder {
    #[new]
    fn new(py: Python<'_>, name: String, base: &str, base_pose: PyReadonlyArray2<f64>) -> PyResult<Self> {
        let base = BaseKind::parse(base).py(py)?;
        let base_pose = iso_from(py, ErrorKind::Robot, "base_pose", &base_pose)?;
        Ok(RobotBuilder { name, base, base_pose, links: Vec::new(), joints: Vec::new(), ignore: Vec::new(), built: false })
    }

    fn add_link(&mut self, py: Python<'_>, name: String) -> PyResult<usize> {
        self.unbuilt(py)?;
        self.links.push((name, Vec::new(), 0.0));
        Ok(self.links.len() - 1)
    }

    fn add_primitive(&mut self, py: Python<'_>, link: usize, shape: &str, dims: Vec<f64>, pose: PyReadonlyArray2<f64>) -> PyResult<()> {
        self.unbuilt(py)?;
        let field = self.link_field(py, link)?;
        let pose = iso_from(py, ErrorKind::Robot, &format!("{field}.pose"), &pose)?;
        let piece = primitive(py, ErrorKind::Robot, &field, shape, &dims, pose)?;
        self.links[link].1.push(piece);
        Ok(())
    }

    /// Add a triangle mesh to a link. `tolerance`: make a non-convex mesh convex pieces that
    /// reach at most about that far past it (its hull, else a convex decomposition); None
    /// keeps it exact (see `MeshModel`).
    #[pyo3(signature = (link, vertices, faces, pose, tolerance=None))]
    fn add_mesh(
        &mut self,
        py: Python<'_>,
        link: usize,
        vertices: PyReadonlyArray2<f64>,
        faces: PyReadonlyArray2<i64>,
        pose: PyReadonlyArray2<f64>,
        tolerance: Option<f64>,
    ) -> PyResult<()> {
        self.unbuilt(py)?;
        let field = self.link_field(py, link)?;
        let pose = iso_from(py, ErrorKind::Robot, &format!("{field}.pose"), &pose)?;
        let (v, f) = mesh_arrays(py, ErrorKind::Robot, &field, &vertices, &faces)?;
        let model = tolerance.map_or(MeshModel::Exact, |tolerance| MeshModel::Convex { tolerance });
        let (pieces, excess) = guard(py, || {
            py.detach(|| Piece::from_mesh_cached(&field, &v, &f, pose, model, morseplan_core::cache::global()))
                .map_err(|mut e| {
                    e.kind = ErrorKind::Robot;
                    e
                })
                .py(py)
        })?;
        self.links[link].1.extend(pieces);
        self.links[link].2 = self.links[link].2.max(excess);
        Ok(())
    }

    /// Add a joint. A fixed joint has no axis (whatever is given is ignored, as URDF allows
    /// `<axis xyz="0 0 0"/>` there); `mimic` = (name of the joint followed, multiplier, offset);
    /// `locked`: a fixed joint that holds a movable one at a value (see `Joint::locked`).
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (name, parent, child, kind, origin, axis, post, lower, upper, mimic=None, locked=false))]
    fn add_joint(
        &mut self,
        py: Python<'_>,
        name: String,
        parent: usize,
        child: usize,
        kind: &str,
        origin: PyReadonlyArray2<f64>,
        axis: Vec<f64>,
        post: PyReadonlyArray2<f64>,
        lower: f64,
        upper: f64,
        mimic: Option<(String, f64, f64)>,
        locked: bool,
    ) -> PyResult<()> {
        self.unbuilt(py)?;
        let field = format!("joint '{name}'");
        let kind = JointKind::parse(kind).py(py)?;
        let origin = iso_from(py, ErrorKind::Robot, &format!("{field}.origin"), &origin)?;
        let post = iso_from(py, ErrorKind::Robot, &format!("{field}.post"), &post)?;
        let axis = if kind == JointKind::Fixed {
            nalgebra::Vector3::z_axis()
        } else {
            let a = vec3(py, ErrorKind::Robot, &format!("{field}.axis"), &axis)?;
            if a.norm() < 1e-12 {
                return Err(field_error(
                    py,
                    ErrorKind::Robot,
                    &format!("{field}.axis"),
                    format!("{axis:?}"),
                    "a moving joint's axis must be a non-zero vector",
                ));
            }
            Unit::new_normalize(a)
        };
        self.joints.push(PendingJoint { name, parent, child, kind, origin, axis, post, lower, upper, mimic, locked });
        Ok(())
    }

    /// Exclude a pair of links from self-collision checks (as an SRDF would).
    fn ignore_pair(&mut self, py: Python<'_>, a: usize, b: usize) -> PyResult<()> {
        self.unbuilt(py)?;
        self.ignore.push((a, b));
        Ok(())
    }

    fn build(&mut self, py: Python<'_>) -> PyResult<RobotCore> {
        self.unbuilt(py)?;
        let mut joints = Vec::with_capacity(self.joints.len());
        for j in &self.joints {
            let mimic = match &j.mimic {
                None => None,
                Some((followed, multiplier, offset)) => match self.joints.iter().position(|o| &o.name == followed) {
                    Some(k) => Some(Mimic { joint: k, multiplier: *multiplier, offset: *offset }),
                    None => return Err(field_error(py, ErrorKind::Robot, &format!("joint '{}'.mimic", j.name), followed, "no joint of that name to follow")),
                },
            };
            joints.push(Joint {
                name: j.name.clone(),
                parent: j.parent,
                child: j.child,
                kind: j.kind,
                origin: j.origin,
                axis: j.axis,
                post: j.post,
                lower: j.lower,
                upper: j.upper,
                mimic,
                locked: j.locked,
            });
        }
        self.joints.clear();
        self.built = true;
        // Covers and self-clearance tables take seconds for a mesh arm without the cache.
        let (name, base, base_pose, ignore, raw) = (self.name.clone(), self.base, self.base_pose, self.ignore.clone(), std::mem::take(&mut self.links));
        let robot = py
            .detach(move || {
                let links = raw.into_iter().map(|(n, p, excess)| Link { model_excess: excess, ..Link::new(n, p) }).collect();
                RobotModel::new(name, base, base_pose, links, joints, &ignore)
            })
            .py(py)?;
        Ok(RobotCore { robot: Arc::new(robot) })
    }
}

impl RobotBuilder {
    fn unbuilt(&self, py: Python<'_>) -> PyResult<()> {
        if self.built {
            return Err(field_error(
                py,
                ErrorKind::Robot,
                "RobotBuilder",
                "already built",
                "build() was called: a builder builds one robot; start a new RobotBuilder",
            ));
        }
        Ok(())
    }

    fn link_field(&self, py: Python<'_>, link: usize) -> PyResult<String> {
        match self.links.get(link) {
            Some((name, _, _)) => Ok(format!("link '{name}'")),
            None => Err(field_error(py, ErrorKind::Robot, "link", link, &format!("no such link (robot has {})", self.links.len()))),
        }
    }
}

#[pyclass(module = "morseplan._core", frozen)]
pub struct RobotCore {
    pub robot: Arc<RobotModel>,
}

#[pymethods]
impl RobotCore {
    #[getter]
    fn dof(&self) -> usize {
        self.robot.dof()
    }
    #[getter]
    fn name(&self) -> String {
        self.robot.name.clone()
    }
    #[getter]
    fn base(&self) -> &'static str {
        self.robot.base.name()
    }
    #[getter]
    fn link_names(&self) -> Vec<String> {
        self.robot.links.iter().map(|l| l.name.clone()).collect()
    }
    /// Link pairs checked for self-collision.
    #[getter]
    fn self_collision_pairs(&self) -> Vec<(usize, usize)> {
        self.robot.self_pairs.clone()
    }
    /// Per link: is it checked as spheres (every piece a ball: the fast path)?
    #[getter]
    fn sphere_links(&self) -> Vec<bool> {
        self.robot.links.iter().map(|l| l.spheres.is_some()).collect()
    }
    /// Per link, its collision model: (piece kinds, cover spheres, cover excess, cover
    /// tolerance, how far the pieces reach past the meshes given). The cover is 0 spheres for
    /// links tested as their pieces alone (primitives) or as their own spheres.
    fn collision_model(&self) -> Vec<(Vec<&'static str>, usize, f64, f64, f64)> {
        self.robot
            .links
            .iter()
            .map(|l| {
                let kinds = l.pieces.iter().map(|p| solid_kind(&p.solid)).collect();
                match &l.cover {
                    Some(c) => (kinds, c.spheres.len(), c.excess, c.tolerance, l.model_excess),
                    None => (kinds, 0, 0.0, 0.0, l.model_excess),
                }
            })
            .collect()
    }
    /// Spheres of the sphere links, all together.
    #[getter]
    fn num_spheres(&self) -> usize {
        self.robot.spheres.len()
    }
    /// A conservative sphere cover of link `link`'s geometry (see `Robot.spherized`): sphere
    /// centres in the link frame (n, 3), radii (n,), and how far at most a sphere reaches past
    /// the geometry.
    #[pyo3(signature = (link, tolerance, max_spheres))]
    fn sphere_cover<'py>(
        &self,
        py: Python<'py>,
        link: usize,
        tolerance: f64,
        max_spheres: usize,
    ) -> PyResult<(Bound<'py, numpy::PyArray2<f64>>, Vec<f64>, f64)> {
        let Some(l) = self.robot.links.get(link) else {
            return Err(field_error(py, ErrorKind::Robot, "link", link, &format!("no such link (robot has {})", self.robot.links.len())));
        };
        let (spheres, excess) = guard(py, || py.detach(|| morseplan_core::geometry::cover::cover(&l.pieces, tolerance, max_spheres)).py(py))?;
        let flat: Vec<f64> = spheres.iter().flat_map(|(c, _)| [c.x, c.y, c.z]).collect();
        Ok((crate::convert::array2(py, flat, 3)?, spheres.iter().map(|s| s.1).collect(), excess))
    }
    /// Pieces of each link: (kind, pose in link frame) — for drawing and export.
    fn link_piece_kinds(&self) -> Vec<Vec<&'static str>> {
        self.robot.links.iter().map(|l| l.pieces.iter().map(|p| solid_kind(&p.solid)).collect()).collect()
    }
    /// World pose (4x4) of every link at configuration q.
    fn link_poses(&self, py: Python<'_>, q: Vec<f64>) -> PyResult<Vec<[[f64; 4]; 4]>> {
        if q.len() != self.robot.dof() {
            return Err(field_error(py, ErrorKind::Query, "q", format!("{} values", q.len()), &format!("the robot has {} DOF", self.robot.dof())));
        }
        let mut poses = vec![Iso::identity(); self.robot.links.len()];
        self.robot.link_poses(&q, &mut poses);
        Ok(poses.iter().map(iso_to_matrix).collect())
    }
    /// World poses [x, y, z, qw, qx, qy, qz] of every link for each configuration: (n, links, 7).
    fn link_poses_xyzq<'py>(&self, py: Python<'py>, configs: PyReadonlyArray2<f64>) -> PyResult<Bound<'py, numpy::PyArray3<f64>>> {
        let a = configs.as_array();
        let dof = self.robot.dof();
        if a.ndim() != 2 || a.shape()[1] != dof {
            return Err(field_error(py, ErrorKind::Query, "configs", format!("shape {:?}", a.shape()), &format!("must be (n, {dof})")));
        }
        let nl = self.robot.links.len();
        let mut poses = vec![Iso::identity(); nl];
        let mut out = Vec::with_capacity(a.shape()[0] * nl * 7);
        let mut q = vec![0.0; dof];
        for row in a.outer_iter() {
            for (k, x) in row.iter().enumerate() {
                q[k] = *x;
            }
            self.robot.link_poses(&q, &mut poses);
            for p in &poses {
                out.extend_from_slice(&crate::convert::iso_to_xyzq(p));
            }
        }
        numpy::PyArray1::from_vec(py, out).reshape([a.shape()[0], nl, 7])
    }

    /// Fingerprint of the robot (geometry, joints, limits, self-collision pairs).
    fn fingerprint(&self) -> u64 {
        self.robot.fingerprint()
    }
    /// Default metric weights of the configuration space.
    fn default_weights(&self) -> Vec<f64> {
        self.robot.default_weights()
    }
    fn default_position_resolution(&self) -> f64 {
        morseplan_core::robot::default_position_resolution(&self.robot)
    }
}

/// A hull's vertices (n, 3) and triangles (m, 3), for Python.
type Hull<'py> = (Bound<'py, numpy::PyArray2<f64>>, Bound<'py, numpy::PyArray2<u32>>);

/// Convex hull of a point set (n, 3): (vertices, triangles). Used by Robot.simplified().
#[pyfunction]
pub fn convex_hull<'py>(py: Python<'py>, points: PyReadonlyArray2<f64>) -> PyResult<Hull<'py>> {
    let a = points.as_array();
    if a.ndim() != 2 || a.shape()[1] != 3 || a.shape()[0] < 4 || a.iter().any(|x| !x.is_finite()) {
        return Err(field_error(py, ErrorKind::Robot, "points", format!("shape {:?}", a.shape()), "need at least 4 finite 3D points"));
    }
    let pts: Vec<Point3<f64>> = a.outer_iter().map(|r| Point3::new(r[0], r[1], r[2])).collect();
    let (v, f) = guard(py, || Ok(py.detach(|| parry3d_f64::transformation::convex_hull(&pts))))?;
    if f.is_empty() {
        return Err(field_error(py, ErrorKind::Robot, "points", pts.len(), "points are flat: no 3D convex hull"));
    }
    let flat_v: Vec<f64> = v.iter().flat_map(|p| [p.x, p.y, p.z]).collect();
    let flat_f: Vec<u32> = f.iter().flat_map(|t| *t).collect();
    Ok((crate::convert::array2(py, flat_v, 3)?, crate::convert::array2_u32(py, flat_f, 3)?))
}
