//! Collision checking of a robot against the static world and itself.
//!
//! Links come in two kinds. A link whose geometry is all balls is a *sphere link* and is tested
//! sphere by sphere in closed form (`spheres`); any other link is tested piece by piece with
//! parry (and the OBB test for box pairs). A robot may mix both.
//!
//! Configuration validity is the usual test; `clearance` also says whether every link is
//! farther from everything than a margin, which is what the interval proofs of motion
//! validation (`motion`) need: if at the middle of an interval every link (every sphere) is
//! farther from every obstacle than it can move within the interval, no configuration of the
//! interval collides.

mod checker;
mod motion;
mod pieces;
mod spheres;
mod world;

pub use checker::{Checker, Clearance, Scratch};
pub use motion::{merge_spans, Bisection, FirstLevels, MotionBound, Step, ValidationMode, CERTIFY_DEPTH};
pub use pieces::{link_hits_world, links_clearance, links_intersect};
pub use spheres::{link_vs_link, Placed, SphereMargins};
pub(crate) use world::fmax;
pub use world::World;

/// Worlds, robots and checkers the tests of this crate share.
#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::geometry::{Iso, Piece, V3};
    use crate::robot::{tests::box_link, BaseKind, RobotModel};
    use nalgebra::Point3;
    use parry3d_f64::bounding_volume::Aabb;
    use std::sync::Arc;

    /// A 20 x 20 room with a wall across the middle that has a door gap at y in [-2, 2].
    pub fn walled_room() -> World {
        let bounds = Aabb::new(Point3::new(-10.0, -10.0, -1.0), Point3::new(10.0, 10.0, 1.0));
        let wall = |cy: f64, hy: f64| Piece::cuboid(V3::new(0.5, hy, 1.0), Iso::translation(0.0, cy, 0.0)).unwrap();
        World::new(bounds, vec![("wall".into(), Iso::identity(), vec![wall(6.0, 4.0), wall(-6.0, 4.0)])])
    }

    pub fn planar_box_robot() -> RobotModel {
        RobotModel::new("box", BaseKind::Planar3, Iso::identity(), vec![box_link("body", 1.0, 0.5, 0.5, V3::zeros())], vec![], &[]).unwrap()
    }

    pub fn room_checker() -> Checker {
        let world = Arc::new(walled_room());
        let robot = Arc::new(planar_box_robot());
        let space = robot.space(&world.bounds, 0.02, 0.05);
        Checker::new(world, robot, space)
    }

    /// A table-top of primitives of every kind the sphere path handles, plus a convex hull and a
    /// non-convex mesh, around the test arm of `robot::tests::sphere_arm`.
    pub fn arm_world() -> World {
        let bounds = Aabb::new(Point3::new(-2.0, -2.0, -1.0), Point3::new(2.0, 2.0, 2.0));
        let l_prism = {
            let (v, f) = crate::geometry::tests::l_prism_scaled(0.1);
            Piece::from_mesh("l", &v, &f, Iso::identity()).unwrap()
        };
        let hull = {
            let pts: Vec<[f64; 3]> = vec![[0.0, 0.0, 0.0], [0.2, 0.0, 0.0], [0.0, 0.15, 0.0], [0.0, 0.0, 0.25], [0.15, 0.12, 0.1], [0.05, 0.2, 0.2]];
            let p3: Vec<Point3<f64>> = pts.iter().map(|p| Point3::new(p[0], p[1], p[2])).collect();
            let (v, f) = parry3d_f64::transformation::convex_hull(&p3);
            let v: Vec<[f64; 3]> = v.iter().map(|p| [p.x, p.y, p.z]).collect();
            Piece::from_mesh("hull", &v, &f, Iso::identity()).unwrap()
        };
        let rot = |x: f64, y: f64, z: f64, r: V3| Iso::new(V3::new(x, y, z), r);
        World::new(
            bounds,
            vec![
                ("table".into(), Iso::translation(0.5, 0.0, 0.0), vec![Piece::cuboid(V3::new(0.3, 0.6, 0.02), Iso::identity()).unwrap()]),
                ("post".into(), rot(0.35, 0.3, 0.4, V3::new(0.3, 0.0, 0.2)), vec![Piece::cylinder(0.04, 0.2, Iso::identity()).unwrap()]),
                ("ball".into(), Iso::translation(0.1, -0.35, 0.5), vec![Piece::ball(0.08, Iso::identity()).unwrap()]),
                ("rail".into(), rot(-0.3, 0.2, 0.5, V3::new(1.0, 0.2, 0.0)), vec![Piece::capsule(0.03, 0.25, Iso::identity()).unwrap()]),
                ("rock".into(), rot(-0.2, -0.3, 0.2, V3::new(0.0, 0.5, 0.3)), hull),
                ("bracket".into(), rot(0.1, 0.25, 0.55, V3::new(0.4, 0.1, 0.0)), l_prism),
                ("shelf".into(), rot(-0.45, -0.1, 0.35, V3::new(0.0, 0.0, 0.3)), vec![Piece::cuboid(V3::new(0.1, 0.25, 0.01), Iso::identity()).unwrap()]),
            ],
        )
    }

    pub fn arm_checker() -> Checker {
        let world = Arc::new(arm_world());
        let robot = Arc::new(crate::robot::tests::sphere_arm());
        let space = robot.space(&world.bounds, 0.01, 0.05);
        Checker::new(world, robot, space)
    }
}
