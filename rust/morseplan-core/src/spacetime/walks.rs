//! Random walks on a body's roadmap, traversed back and forth at uniform speed (the paper's
//! moving obstacles). Obstacle i draws from its own random stream of `seed`.

use super::body::{MovingBody, Obstacles};
use super::trajectory::{Repeat, Trajectory};
use crate::collision::{Checker, World};
use crate::error::{fmt_config, CoreError, ErrorKind, Result};
use crate::graph::complex::Complex;
use crate::limits::Limits;
use crate::progress::{Cancel, Progress};
use crate::rng::Rng;
use crate::roadmap::{BuildParams, Roadmap};
use crate::robot::{default_position_resolution, RobotModel, DEFAULT_ANGULAR_RESOLUTION};
use std::sync::Arc;

const STREAM_WALK: u64 = 0x3000_0000;

/// Vertices of a walk of `steps` edges from a random vertex of the largest component,
/// never turning straight back when another way exists.
pub fn random_walk(prm: &Complex, rng: &mut Rng, steps: usize) -> Option<Vec<u32>> {
    let n = prm.num_vertices();
    let mut sizes = vec![0usize; prm.num_components.max(1)];
    for &c in &prm.component {
        sizes[c as usize] += 1;
    }
    let big = (0..sizes.len()).max_by_key(|&c| (sizes[c], std::cmp::Reverse(c)))? as u32;
    if sizes[big as usize] < 2 {
        return None;
    }
    let members: Vec<u32> = (0..n as u32).filter(|&v| prm.component[v as usize] == big).collect();
    let mut walk = vec![members[rng.below(members.len())]];
    for _ in 0..steps {
        let v = *walk.last().unwrap();
        let prev = if walk.len() > 1 { walk[walk.len() - 2] } else { NO_VERTEX };
        let nb: Vec<u32> = prm.neighbours(v as usize).iter().copied().filter(|&u| u != prev).collect();
        let next = if nb.is_empty() { prev } else { nb[rng.below(nb.len())] };
        walk.push(next);
    }
    Some(walk)
}

const NO_VERTEX: u32 = u32::MAX;

/// A ping-pong trajectory along a random walk at `speed` (metric units per second).
pub fn walk_trajectory(prm: &Complex, seed: u64, index: u64, steps: usize, speed: f64) -> Option<Trajectory> {
    let mut rng = Rng::new(seed, STREAM_WALK + index);
    let walk = random_walk(prm, &mut rng, steps)?;
    let dof = prm.dof;
    let mut configs = Vec::with_capacity(walk.len() * dof);
    let mut times = Vec::with_capacity(walk.len());
    let mut t = 0.0;
    for (k, &v) in walk.iter().enumerate() {
        if k > 0 {
            let d = prm.space.distance(prm.vertex(walk[k - 1] as usize), prm.vertex(v as usize));
            if d <= 0.0 {
                continue;
            }
            t += d / speed;
        }
        configs.extend_from_slice(prm.vertex(v as usize));
        times.push(t);
    }
    Trajectory::new(dof, configs, times, Repeat::PingPong, "walk").ok()
}

/// The paper's moving obstacles: how many, their speed, and the walks they follow.
#[derive(Clone, Debug)]
pub struct RandomObstacles {
    pub count: usize,
    pub seed: u64,
    /// Speed along the walk (metric units of the body's space per second).
    pub speed: f64,
    /// Edges per walk.
    pub steps: usize,
    /// Samples of the body's own roadmap when none is given.
    pub prm_samples: usize,
    /// Limits of the body's roadmap and of the walks' memory.
    pub limits: Limits,
    /// Polled once per walk drawn and by the body's roadmap build.
    pub cancel: Cancel,
}

impl RandomObstacles {
    /// Memory of the walks: per waypoint a configuration, a time and a segment box.
    fn check(&self, dof: usize) -> Result<()> {
        for (name, v) in [("steps", self.steps), ("prm_samples", self.prm_samples)] {
            if v == 0 {
                return Err(CoreError::obstacle(name, 0, "must be > 0"));
            }
        }
        if !(self.speed.is_finite() && self.speed > 0.0) {
            return Err(CoreError::obstacle("speed", self.speed, "must be a finite number > 0"));
        }
        let waypoints = self.count as f64 * (self.steps as f64 + 1.0);
        let bytes = waypoints * (8.0 * dof as f64 + 8.0 + 48.0);
        let field = if self.count > self.steps { "obstacles" } else { "steps" };
        let value = if self.count > self.steps { self.count } else { self.steps };
        self.limits.check_memory(field, value, bytes, &format!("{} moving obstacles of {} steps", self.count, self.steps))
    }
}

/// The robot's start must be a valid configuration of its own space, clear of the scene.
fn check_avoid(a: &Avoid) -> Result<()> {
    a.checker.space.check_config("avoid", a.start)?;
    let mut s = a.checker.scratch();
    if !a.checker.is_valid(a.start, &mut s) {
        return Err(CoreError::query("avoid", fmt_config(a.start), "configuration is in collision with the static scene"));
    }
    Ok(())
}

/// Where the robot starts: walks whose body would touch it there before it can cross one roadmap
/// edge are redrawn (a body next to the start and heading for it leaves no escape, which says
/// nothing about the planners).
pub struct Avoid<'a> {
    pub checker: &'a Checker,
    pub start: &'a [f64],
    /// How long the start must stay clear (seconds).
    pub horizon: f64,
}

impl RandomObstacles {
    pub const DEFAULT_STEPS: usize = 30;
    pub const DEFAULT_PRM_SAMPLES: usize = 2000;
    pub const DEFAULT_SPEED: f64 = 1.0;
}

/// Walks tried per obstacle before giving up on placing it.
const ATTEMPTS: u64 = 100;
/// Time step of the start-clearance check.
const AVOID_STEP: f64 = 0.02;

/// Draw `p.count` copies of `model`, each on a random walk of the body's roadmap `prm` (built
/// over `world` when None).
pub fn random_bodies(
    world: &Arc<World>,
    model: &Arc<RobotModel>,
    p: &RandomObstacles,
    prm: Option<&Roadmap>,
    avoid: Option<&Avoid>,
) -> Result<Vec<MovingBody>> {
    p.check(model.dof())?;
    if let Some(a) = avoid {
        check_avoid(a)?;
    }
    let built;
    let prm = match prm {
        Some(r) => r,
        None => {
            built = body_roadmap(world, model, p)?;
            &built
        }
    };
    let mut bodies = Vec::with_capacity(p.count);
    for i in 0..p.count as u64 {
        let mut made = None;
        for attempt in 0..ATTEMPTS {
            p.cancel.check()?;
            let Some(traj) = walk_trajectory(&prm.complex, p.seed, i * 1000 + attempt, p.steps, p.speed) else { break };
            let body = MovingBody::new(format!("obstacle{i}"), model.clone(), prm.checker.space.clone(), traj)?;
            let obstacles = Obstacles { bodies: vec![body] };
            if !avoid.is_some_and(|a| touches_start(&obstacles, a)) {
                made = obstacles.bodies.into_iter().next();
                break;
            }
        }
        match made {
            Some(b) => bodies.push(b),
            None => {
                return Err(CoreError::obstacle(
                    "obstacles",
                    p.count,
                    format!("could not place moving obstacle {i}: its roadmap has no edge to walk on, or every walk starts on the robot"),
                ))
            }
        }
    }
    Ok(bodies)
}

/// A roadmap for the body over the static scene (no topology): the graph its walks follow.
fn body_roadmap(world: &Arc<World>, model: &Arc<RobotModel>, p: &RandomObstacles) -> Result<Roadmap> {
    let space = model.space(&world.bounds, default_position_resolution(model), DEFAULT_ANGULAR_RESOLUTION);
    let checker = Arc::new(Checker::new(world.clone(), model.clone(), space));
    let mut bp = BuildParams::new(p.prm_samples, p.seed ^ 0x0B57_AC1E);
    bp.topology = false;
    bp.limits = p.limits;
    bp.progress = Some(Arc::new(Progress::cancellable(p.cancel.clone())));
    Roadmap::build(checker, &bp).map_err(|mut e| {
        if e.is_interrupted() {
            return e;
        }
        e.kind = ErrorKind::Obstacle;
        e.reason = format!("the moving obstacle's body does not fit in the scene: {}", e.reason);
        e
    })
}

fn touches_start(obstacles: &Obstacles, a: &Avoid) -> bool {
    let mut s = obstacles.scratch(a.checker);
    let steps = ((a.horizon / AVOID_STEP).ceil() as usize).clamp(1, 2000);
    (0..=steps).any(|k| obstacles.hits(a.checker, a.start, a.horizon * k as f64 / steps as f64, 0, &mut s))
}
