//! `cargo bench -p morseplan-core`: the core's hot paths on the built-in House scene
//! (read from python/morseplan/data/house.json, the scene the Python package ships).
//!
//! Reported per iteration; checks per second = items / time (divan prints throughput).

use divan::counter::ItemsCount;
use divan::{black_box, Bencher};
use morseplan_core::collision::{Checker, World};
use morseplan_core::geometry::{Iso, Piece, V3};
use morseplan_core::graph::search::SearchWs;
use morseplan_core::rng::Rng;
use morseplan_core::roadmap::{BuildParams, Roadmap};
use morseplan_core::robot::{default_position_resolution, BaseKind, Link, RobotModel, DEFAULT_ANGULAR_RESOLUTION};
use morseplan_core::topology::diverse::DiverseParams;
use nalgebra::{Point3, UnitQuaternion};
use parry3d_f64::bounding_volume::Aabb;
use std::sync::{Arc, OnceLock};

fn main() {
    divan::main();
}

/// The built-in House: box obstacles and a planar box robot.
fn house_checker() -> Arc<Checker> {
    static C: OnceLock<Arc<Checker>> = OnceLock::new();
    C.get_or_init(|| {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../python/morseplan/data/house.json");
        let doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).expect("house.json")).expect("valid JSON");
        let v3 = |v: &serde_json::Value| V3::new(v[0].as_f64().unwrap(), v[1].as_f64().unwrap(), v[2].as_f64().unwrap());
        let b = &doc["bounds"];
        let bounds = Aabb::new(Point3::from(v3(&b["lower"])), Point3::from(v3(&b["upper"])));
        let obstacles = doc["obstacles"]
            .as_array()
            .unwrap()
            .iter()
            .map(|o| {
                let yaw = o.get("rpy_deg").map_or(0.0, |r| r[2].as_f64().unwrap().to_radians());
                let pose = Iso::from_parts(v3(&o["xyz"]).into(), UnitQuaternion::from_euler_angles(0.0, 0.0, yaw));
                let piece = Piece::cuboid(v3(&o["size"]) * 0.5, Iso::identity()).unwrap();
                (o["name"].as_str().unwrap().to_string(), pose, vec![piece])
            })
            .collect();
        let world = Arc::new(World::new(bounds, obstacles));
        let size = v3(&doc["robot"]["size"]);
        let link = Link::new("body", vec![Piece::cuboid(size * 0.5, Iso::identity()).unwrap()]);
        let robot = Arc::new(RobotModel::new("base", BaseKind::Planar3, Iso::identity(), vec![link], vec![], &[]).unwrap());
        let space = robot.space(&world.bounds, default_position_resolution(&robot), DEFAULT_ANGULAR_RESOLUTION);
        Arc::new(Checker::new(world, robot, space))
    })
    .clone()
}

fn house_roadmap() -> Arc<Roadmap> {
    static R: OnceLock<Arc<Roadmap>> = OnceLock::new();
    R.get_or_init(|| Arc::new(Roadmap::build(house_checker(), &BuildParams::new(10_000, 1)).unwrap())).clone()
}

const START: [f64; 3] = [-56.0, 30.0, 0.0];
const GOAL: [f64; 3] = [58.0, 40.0, 0.0];

#[divan::bench]
fn validity_checks_planar_box_house(bencher: Bencher) {
    let c = house_checker();
    let mut rng = Rng::new(9, 0);
    let n = 100_000;
    let mut qs = vec![0.0; n * 3];
    for q in qs.chunks_mut(3) {
        c.space.sample_uniform(&mut rng, q);
    }
    let mut s = c.scratch();
    bencher.counter(ItemsCount::new(n)).bench_local(|| {
        let mut free = 0;
        for q in qs.chunks(3) {
            free += c.is_valid(black_box(q), &mut s) as usize;
        }
        free
    });
}

#[divan::bench]
fn motion_validation_roadmap_edges(bencher: Bencher) {
    let rm = house_roadmap();
    let c = &rm.checker;
    let cx = &rm.complex;
    let edges: Vec<(u32, u32)> = cx.edges.iter().step_by(16).copied().collect();
    let mut s = c.scratch();
    bencher
        .counter(ItemsCount::new(edges.len()))
        .bench_local(|| edges.iter().filter(|&&(a, b)| c.motion_valid(cx.vertex(a as usize), cx.vertex(b as usize), false, &mut s)).count());
}

#[divan::bench(sample_count = 10)]
fn complex_build_house_10k(bencher: Bencher) {
    let c = house_checker();
    let mut p = BuildParams::new(10_000, 1);
    p.topology = false;
    bencher.bench(|| Roadmap::build(c.clone(), &p).unwrap().complex.num_edges());
}

#[divan::bench(sample_count = 10)]
fn full_build_with_topology_house_10k(bencher: Bencher) {
    let c = house_checker();
    bencher.bench(|| Roadmap::build(c.clone(), &BuildParams::new(10_000, 1)).unwrap().complex.num_edges());
}

#[divan::bench]
fn astar_static_query_house(bencher: Bencher) {
    let rm = house_roadmap();
    let ov = rm.overlay(&START, &GOAL).unwrap();
    let mut ws = SearchWs::default();
    bencher.bench_local(|| rm.shortest(&ov, &mut ws).unwrap().cost);
}

#[divan::bench]
fn connect_and_query_house(bencher: Bencher) {
    let rm = house_roadmap();
    let mut ws = SearchWs::default();
    bencher.bench_local(|| {
        let ov = rm.overlay(&START, &GOAL).unwrap();
        rm.shortest(&ov, &mut ws).unwrap().cost
    });
}

#[divan::bench]
fn dijkstra_full_tree_house(bencher: Bencher) {
    let rm = house_roadmap();
    let ov = rm.overlay(&START, &GOAL).unwrap();
    let g = morseplan_core::graph::search::QueryGraph::new(&rm.complex, &ov);
    let mut ws = SearchWs::default();
    bencher.bench_local(|| morseplan_core::graph::search::shortest_tree(&g, &Default::default(), ov.start_node(), &mut ws).dist.len());
}

#[divan::bench]
fn diverse_paths_k10_house(bencher: Bencher) {
    let rm = house_roadmap();
    let ov = rm.overlay(&START, &GOAL).unwrap();
    let p = DiverseParams::new(10);
    let mut ws = SearchWs::default();
    bencher.bench_local(|| rm.diverse(&ov, &p, &mut ws).unwrap().paths.len());
}
