//! Python bindings of morseplan (`morseplan._core`): conversions, errors and GIL handling only;
//! all planning work lives in `morseplan-core`.

mod convert;
mod dynamic;
mod errors;
mod roadmap;
mod scene;

use pyo3::prelude::*;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<scene::SceneBuilder>()?;
    m.add_class::<scene::SceneCore>()?;
    m.add_class::<scene::RobotBuilder>()?;
    m.add_class::<scene::RobotCore>()?;
    m.add_class::<roadmap::RoadmapCore>()?;
    m.add_class::<roadmap::ProgressCore>()?;
    m.add_class::<dynamic::ObstaclesCore>()?;
    m.add_class::<dynamic::QueryCore>()?;
    m.add_function(wrap_pyfunction!(scene::convex_hull, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
