//! Conversions between numpy arrays and core types, with input checks that name the field.

use crate::errors::field_error;
use morseplan_core::geometry::Iso;
use morseplan_core::ErrorKind;
use nalgebra::{Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;

/// A 4x4 homogeneous matrix with an orthonormal rotation block.
pub fn iso_from(py: Python<'_>, kind: ErrorKind, field: &str, m: &PyReadonlyArray2<f64>) -> PyResult<Iso> {
    let a = m.as_array();
    if a.shape() != [4, 4] {
        return Err(field_error(py, kind, field, format!("shape {:?}", a.shape()), "a pose must be a 4x4 homogeneous matrix"));
    }
    if a.iter().any(|x| !x.is_finite()) {
        return Err(field_error(py, kind, field, "non-finite entries", "pose entries must be finite"));
    }
    let r = Matrix3::from_fn(|i, j| a[[i, j]]);
    let err = (r.transpose() * r - Matrix3::identity()).abs().max();
    if err > 1e-6 || r.determinant() < 0.0 {
        return Err(field_error(py, kind, field, format!("rotation error {err:.2e}"), "the rotation block is not a proper rotation (orthonormal, det = +1)"));
    }
    let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    Ok(Iso::from_parts(Translation3::new(a[[0, 3]], a[[1, 3]], a[[2, 3]]), rot))
}

pub fn iso_to_matrix(iso: &Iso) -> [[f64; 4]; 4] {
    let h = iso.to_homogeneous();
    let mut m = [[0.0; 4]; 4];
    for (i, row) in m.iter_mut().enumerate() {
        for (j, x) in row.iter_mut().enumerate() {
            *x = h[(i, j)];
        }
    }
    m
}

/// Pose as [x, y, z, qw, qx, qy, qz] (the trace format).
pub fn iso_to_xyzq(iso: &Iso) -> [f64; 7] {
    let t = iso.translation.vector;
    let q = iso.rotation.quaternion();
    [t.x, t.y, t.z, q.w, q.i, q.j, q.k]
}

pub fn vec3(py: Python<'_>, kind: ErrorKind, field: &str, v: &[f64]) -> PyResult<Vector3<f64>> {
    if v.len() != 3 || v.iter().any(|x| !x.is_finite()) {
        return Err(field_error(py, kind, field, format!("{v:?}"), "must be 3 finite numbers"));
    }
    Ok(Vector3::new(v[0], v[1], v[2]))
}

/// (n, 3) float array of vertices and (m, 3) integer array of faces.
/// A mesh's vertices and triangles.
pub type MeshData = (Vec<[f64; 3]>, Vec<[u32; 3]>);

pub fn mesh_arrays(py: Python<'_>, kind: ErrorKind, field: &str, v: &PyReadonlyArray2<f64>, f: &PyReadonlyArray2<i64>) -> PyResult<MeshData> {
    if v.shape().len() != 2 || v.shape()[1] != 3 {
        return Err(field_error(py, kind, &format!("{field}.vertices"), format!("shape {:?}", v.shape()), "vertices must be an (n, 3) array"));
    }
    if f.shape().len() != 2 || f.shape()[1] != 3 {
        return Err(field_error(py, kind, &format!("{field}.faces"), format!("shape {:?}", f.shape()), "faces must be an (m, 3) array of triangles"));
    }
    let va = v.as_array();
    let fa = f.as_array();
    let verts: Vec<[f64; 3]> = va.outer_iter().map(|r| [r[0], r[1], r[2]]).collect();
    let mut faces = Vec::with_capacity(fa.shape()[0]);
    for (i, r) in fa.outer_iter().enumerate() {
        if r.iter().any(|&k| k < 0 || k > u32::MAX as i64) {
            return Err(field_error(py, kind, &format!("{field}.faces[{i}]"), format!("{:?}", r.to_vec()), "face indices must be non-negative"));
        }
        faces.push([r[0] as u32, r[1] as u32, r[2] as u32]);
    }
    Ok((verts, faces))
}

/// A flat n x d vector as a numpy (n, d) array.
pub fn array2<'py>(py: Python<'py>, flat: Vec<f64>, d: usize) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let n = flat.len().checked_div(d).unwrap_or(0);
    PyArray1::from_vec(py, flat).reshape([n, d])
}

pub fn array2_u32<'py>(py: Python<'py>, flat: Vec<u32>, d: usize) -> PyResult<Bound<'py, PyArray2<u32>>> {
    let n = flat.len().checked_div(d).unwrap_or(0);
    PyArray1::from_vec(py, flat).reshape([n, d])
}
