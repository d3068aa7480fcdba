//! `cargo bench -p morseplan-core --bench arm`: the sphere fast path and batched motion
//! validation on the built-in 7-DOF arm (61 collision spheres, read from benches/arm_model.json,
//! written by scripts/make_arm.py) at its table and shelf of 12 primitives
//! (python/morseplan/data/arm.json).

use divan::counter::ItemsCount;
use divan::{black_box, Bencher};
use morseplan_core::collision::{Checker, ValidationMode, World};
use morseplan_core::geometry::{Iso, Piece, V3};
use morseplan_core::graph::search::SearchWs;
use morseplan_core::rng::Rng;
use morseplan_core::roadmap::{BuildParams, Roadmap};
use morseplan_core::robot::{BaseKind, Joint, JointKind, Link, RobotModel, DEFAULT_ANGULAR_RESOLUTION};
use nalgebra::{Point3, Unit, UnitQuaternion};
use parry3d_f64::bounding_volume::Aabb;
use serde_json::Value;
use std::sync::{Arc, OnceLock};

fn main() {
    divan::main();
}

fn read(path: &str) -> Value {
    let full = format!("{}/{path}", env!("CARGO_MANIFEST_DIR"));
    serde_json::from_str(&std::fs::read_to_string(&full).expect("data file")).expect("valid JSON")
}

fn v3(v: &Value) -> V3 {
    V3::new(v[0].as_f64().unwrap(), v[1].as_f64().unwrap(), v[2].as_f64().unwrap())
}

fn rpy_pose(xyz: &Value, rpy: Option<&Value>, degrees: bool) -> Iso {
    let r = rpy.map(v3).unwrap_or_else(V3::zeros) * if degrees { std::f64::consts::PI / 180.0 } else { 1.0 };
    Iso::from_parts(v3(xyz).into(), UnitQuaternion::from_euler_angles(r.x, r.y, r.z))
}

fn arm_model() -> RobotModel {
    let m = read("benches/arm_model.json");
    let names: Vec<&str> = m["links"].as_array().unwrap().iter().map(|l| l["name"].as_str().unwrap()).collect();
    let index = |n: &Value| names.iter().position(|x| *x == n.as_str().unwrap()).unwrap();
    let links = m["links"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| {
            let pieces = l["spheres"]
                .as_array()
                .unwrap()
                .iter()
                .map(|s| Piece::ball(s[3].as_f64().unwrap(), Iso::translation(s[0].as_f64().unwrap(), s[1].as_f64().unwrap(), s[2].as_f64().unwrap())).unwrap())
                .collect();
            Link::new(l["name"].as_str().unwrap(), pieces)
        })
        .collect();
    let joints = m["joints"]
        .as_array()
        .unwrap()
        .iter()
        .map(|j| Joint {
            name: j["name"].as_str().unwrap().into(),
            parent: index(&j["parent"]),
            child: index(&j["child"]),
            kind: JointKind::parse(j["type"].as_str().unwrap()).unwrap(),
            origin: rpy_pose(&j["xyz"], Some(&j["rpy"]), false),
            axis: Unit::new_normalize(V3::z()),
            post: Iso::identity(),
            lower: j.get("lower").and_then(Value::as_f64).unwrap_or(0.0),
            upper: j.get("upper").and_then(Value::as_f64).unwrap_or(0.0),
            mimic: None,
            locked: false,
        })
        .collect();
    let ignore: Vec<(usize, usize)> = m["srdf_pairs"].as_array().unwrap().iter().map(|p| (index(&p[0]), index(&p[1]))).collect();
    RobotModel::new("arm7", BaseKind::Fixed, Iso::identity(), links, joints, &ignore).unwrap()
}

fn arm_world() -> World {
    let doc = read("../../python/morseplan/data/arm.json");
    let b = &doc["bounds"];
    let bounds = Aabb::new(Point3::from(v3(&b["lower"])), Point3::from(v3(&b["upper"])));
    let obstacles = doc["obstacles"]
        .as_array()
        .unwrap()
        .iter()
        .map(|o| {
            let f = |k: &str| o[k].as_f64().unwrap();
            let piece = match o["shape"].as_str().unwrap() {
                "box" => Piece::cuboid(v3(&o["size"]) * 0.5, Iso::identity()),
                "sphere" => Piece::ball(f("radius"), Iso::identity()),
                "cylinder" => Piece::cylinder(f("radius"), f("length") * 0.5, Iso::identity()),
                "capsule" => Piece::capsule(f("radius"), f("length") * 0.5, Iso::identity()),
                s => panic!("shape {s}"),
            }
            .unwrap();
            (o["name"].as_str().unwrap().to_string(), rpy_pose(&o["xyz"], o.get("rpy_deg"), true), vec![piece])
        })
        .collect();
    World::new(bounds, obstacles)
}

fn checker(mode: ValidationMode) -> Arc<Checker> {
    static C: OnceLock<[Arc<Checker>; 2]> = OnceLock::new();
    let cs = C.get_or_init(|| {
        let world = Arc::new(arm_world());
        let robot = Arc::new(arm_model());
        let space = robot.space(&world.bounds, morseplan_core::robot::default_position_resolution(&robot), DEFAULT_ANGULAR_RESOLUTION);
        [ValidationMode::Resolution, ValidationMode::Certified].map(|m| Arc::new(Checker::new(world.clone(), robot.clone(), space.clone()).with_mode(m)))
    });
    cs[(mode == ValidationMode::Certified) as usize].clone()
}

fn roadmap() -> Arc<Roadmap> {
    static R: OnceLock<Arc<Roadmap>> = OnceLock::new();
    R.get_or_init(|| Arc::new(Roadmap::build(checker(ValidationMode::Resolution), &BuildParams::new(10_000, 1)).unwrap())).clone()
}

/// One configuration check (forward kinematics, 61 spheres against 12 primitives and the
/// self-collision pairs), on uniformly random configurations (about half of them collide).
#[divan::bench]
fn config_check(bencher: Bencher) {
    let c = checker(ValidationMode::Resolution);
    let mut rng = Rng::new(9, 0);
    let n = 20_000;
    let dof = c.space.dof();
    let mut qs = vec![0.0; n * dof];
    for q in qs.chunks_mut(dof) {
        c.space.sample_uniform(&mut rng, q);
    }
    let mut s = c.scratch();
    bencher.counter(ItemsCount::new(n)).bench_local(|| qs.chunks(dof).filter(|q| c.is_valid(black_box(q), &mut s)).count());
}

/// Candidate edges of the roadmap (every 8th), validated in both modes.
#[divan::bench(args = ["resolution", "certified"])]
fn edge_validation(bencher: Bencher, mode: &str) {
    let rm = roadmap();
    let c = checker(ValidationMode::parse(mode).unwrap());
    let cx = &rm.complex;
    let edges: Vec<(u32, u32)> = cx.edges.iter().step_by(8).copied().collect();
    let mut s = c.scratch();
    bencher
        .counter(ItemsCount::new(edges.len()))
        .bench_local(|| edges.iter().filter(|&&(a, b)| c.motion_valid(cx.vertex(a as usize), cx.vertex(b as usize), false, &mut s)).count());
}

/// The whole build (samples, Rips complex, UOBPRM, Morse function, critical points, regions).
#[divan::bench(sample_count = 3, args = ["resolution", "certified"])]
fn build_10k(bencher: Bencher, mode: &str) {
    let c = checker(ValidationMode::parse(mode).unwrap());
    bencher.bench(|| Roadmap::build(c.clone(), &BuildParams::new(10_000, 1)).unwrap().complex.num_edges());
}

/// Connect the scene's query to the roadmap and find the shortest path (A*).
#[divan::bench]
fn static_query(bencher: Bencher) {
    let rm = roadmap();
    let doc = read("../../python/morseplan/data/arm.json");
    let q = |k: &str| -> Vec<f64> { doc["query"][k].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect() };
    let (start, goal) = (q("start"), q("goal"));
    let mut ws = SearchWs::default();
    bencher.bench_local(|| {
        let ov = rm.overlay(&start, &goal).unwrap();
        rm.shortest(&ov, &mut ws).map(|p| p.cost).unwrap_or(f64::NAN)
    });
}
