//! Khepera: the paper's robotic object-gathering task as a 2-D simulation,
//! with a camera, so that its options are closed-loop controllers over about
//! a hundred primitive steps (sections "Motivating Example" and "Object
//! Gathering"; the published curves used a one-step abstraction instead,
//! [`crate::envs::ObjectGathering`]).
//!
//! **Arena.** A flat 4 m × 3 m room (x rightwards, y upwards, metres). The
//! red root marker is on the left wall at (0, 1.5); the green terminal (A)
//! at (4, 0.6) and the blue terminal (B) at (4, 2.4) are on the right wall,
//! separated by a wall from (3, 1.5) to (4, 1.5): from one terminal the other
//! cannot be seen. Each marker is a coloured panel 0.3 m wide and 0.2 m high
//! with a QR code on it, facing into the room.
//!
//! **Robot.** A disc of radius 6.5 cm (a Khepera III) with differential
//! drive and a control period of 0.25 s. The published robot's 4 actions:
//! `0` forward (4 cm), `1` turn left and `2` turn right (0.1 rad in place),
//! `3` stop. Each motion is scaled by `1 + motion_noise · N(0, 1)` and the
//! heading drifts by `motion_noise · 0.1 rad · N(0, 1)`; stopping is exact.
//! Walls cannot be passed: the robot is pushed back out of any wall it
//! overlaps and slides along it. **A step in contact with a wall is visible
//! in the reward:** `collision_reward` (default −0.01) is added to it.
//!
//! **Camera.** 60° horizontal and 45° vertical field of view, at 8 cm
//! height. For each colour (red, green, blue), the largest visible blob (one
//! marker per colour here): its horizontal position in the image (0 left, 1
//! right), vertical position (0 top, 1 bottom) and apparent size (fraction
//! of the image), all 0 when no part of it is visible. A panel is sampled at
//! 5 points across its width; a point is visible if it is in the field of
//! view, in front of the panel, and the centre wall does not hide it. A QR
//! code is readable only within 0.3 m of its marker, with the marker's
//! centre in the field of view (within 30° of the camera's axis), seen at
//! most 60° off the panel's normal and not hidden. The root shows `1`;
//! a terminal shows `1` when full and `2` when empty. Noise: the blob
//! positions get `observation_noise · N(0, 1)`, the sizes are scaled by
//! `1 + observation_noise · N(0, 1)` (default 0.01; the QR digit is exact).
//!
//! **Observation.** 19 features, as on the published robot: (x, y, size)
//! of red, green and blue, then a one-hot of the 10 QR digits (all 0 when
//! none is readable). Its index is the QR reading alone: 0 for none, `d + 1`
//! for digit `d` (for initiation sets and the expert; the networks see the
//! features). The environment is not discrete: `n_observations` is `None`.
//!
//! **Task.** Object gathering: the robot *arrives* at a marker when its QR
//! code becomes readable; a terminal's digit is fixed at arrival for the
//! whole visit, which ends when the robot is 0.6 m away. Arriving at a full
//! terminal gives +2 and takes an object; at an empty one −2, counts an
//! emptying and refills the other terminal with 2–4 objects. The root gives
//! 0. Start: at the root, 0.25 m from it and facing it (±3 cm, ±0.15 rad:
//! its QR code is readable), 2–4 objects (the same count in both terminals
//! with `fill = "same"`, the default, as in [`crate::envs::ObjectGathering`]),
//! 2 or 3 emptyings to go. Terminated at the last emptying; truncated after
//! `max_steps` primitive steps (default 5,000; the expert needs 2,300 on
//! average and at most about 3,500).
//!
//! **Variants.** `actions = "continuous"` is the same arena, camera, task and
//! noise on two wheel speeds ([`crate::envs::KheperaContinuous`]: inertia, a
//! slippery bay, QR codes blurred at speed); this file's robot shares its
//! `Khepera::conclude` (rewards, arrivals, time limit, observation) and
//! `settle` (walls). `time_reward` adds a reward to every step (unset: 0
//! here, as published).

use crate::env::{EnvError, Environment, Observation, Step};
pub use crate::envs::object_gathering::Fill;
use crate::scene::{self, Beyond, Colour, Layout, RewardMark, Scene};
use crate::Rng;
use rand::Rng as _;

/// The reward of every step of the wheel-speed robot where `time_reward` is
/// unset ([`crate::envs::khepera_continuous::TIME_REWARD`]): the cost of
/// time that makes a faster argument worth something.
pub const CONTINUOUS_TIME_REWARD: f32 = -0.002;

/// Khepera parameters.
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct KheperaConfig {
    /// How the terminals are filled at reset.
    pub fill: Fill,
    /// Primitive steps after which the episode is truncated.
    pub max_steps: usize,
    /// Standard deviation of the blob features' noise.
    pub observation_noise: f32,
    /// Relative standard deviation of each motion.
    pub motion_noise: f32,
    /// Reward added to a step that ends in contact with a wall.
    pub collision_reward: f32,
    /// The robot's actions: the published robot's four (`"discrete"`, the
    /// default) or two wheel speeds ([`crate::envs::KheperaContinuous`]).
    pub actions: KheperaActions,
    /// Reward added to every step: the cost of time. Unset, the actions'
    /// default: 0 for `"discrete"` (the published task),
    /// [`CONTINUOUS_TIME_REWARD`] for `"continuous"`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub time_reward: Option<f32>,
}

/// How the Khepera robot is driven.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum KheperaActions {
    /// Forward, left, right, stop ([`Khepera`]).
    #[default]
    Discrete,
    /// Left and right wheel speeds in m/s ([`crate::envs::KheperaContinuous`]).
    Continuous,
}

impl Default for KheperaConfig {
    fn default() -> Self {
        KheperaConfig {
            fill: Fill::Same,
            max_steps: 5_000,
            observation_noise: 0.01,
            motion_noise: 0.02,
            collision_reward: -0.01,
            actions: KheperaActions::Discrete,
            time_reward: None,
        }
    }
}

/// A [`KheperaConfig`] parameter out of range.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum KheperaConfigError {
    /// `max_steps` out of range.
    #[error(transparent)]
    MaxSteps(#[from] crate::env::MaxStepsError),
    /// A noise level outside [0, 1].
    #[error("{name} must be in [0, 1], found {found}")]
    Noise {
        /// `observation_noise` or `motion_noise`.
        name: &'static str,
        /// Its value.
        found: f32,
    },
    /// `collision_reward` is not finite.
    #[error("collision_reward must be a number")]
    CollisionReward,
    /// `time_reward` is not finite.
    #[error("time_reward must be a number")]
    TimeReward,
}

impl KheperaConfig {
    /// Checks the parameters.
    pub fn check(&self) -> Result<(), KheperaConfigError> {
        crate::env::check_max_steps(self.max_steps)?;
        for (name, found) in [("observation_noise", self.observation_noise), ("motion_noise", self.motion_noise)] {
            if !(0.0..=1.0).contains(&found) {
                return Err(KheperaConfigError::Noise { name, found });
            }
        }
        if !self.collision_reward.is_finite() {
            return Err(KheperaConfigError::CollisionReward);
        }
        if !self.time_reward().is_finite() {
            return Err(KheperaConfigError::TimeReward);
        }
        Ok(())
    }

    /// The reward added to every step: `time_reward`, or the actions'
    /// default when unset.
    pub fn time_reward(&self) -> f32 {
        self.time_reward.unwrap_or(match self.actions {
            KheperaActions::Discrete => 0.0,
            KheperaActions::Continuous => CONTINUOUS_TIME_REWARD,
        })
    }
}

/// Arena width and height (m).
const ARENA: (f32, f32) = (4.0, 3.0);
/// Robot radius (m).
const RADIUS: f32 = 0.065;
/// Distance of one forward step (m).
pub const FORWARD_STEP: f32 = 0.04;
/// Angle of one turning step (rad).
pub const TURN_STEP: f32 = 0.1;
/// Horizontal and vertical field of view (rad).
pub const FOV: (f32, f32) = (60.0 * std::f32::consts::PI / 180.0, 45.0 * std::f32::consts::PI / 180.0);
/// Distance within which a QR code can be read (m).
pub const QR_RANGE: f32 = 0.3;
/// cos 30°: a QR code is read when its marker's centre is in the field of
/// view (30° either side of the camera's axis).
const QR_COS_ANGLE: f32 = 0.866_025_4;
/// tan 30°: half the horizontal field of view.
const TAN_HALF_FOV: f32 = 0.577_350_3;
const QR_COS_INCIDENCE: f32 = 0.5; // cos 60°
const VISIT_EXIT: f32 = 0.6;
const CAMERA_HEIGHT: f32 = 0.08;
const PANEL: (f32, f32, f32) = (0.3, 0.2, 0.15); // width, height, centre height
const SAMPLES: usize = 5;

/// Forward.
pub const FORWARD: usize = 0;
/// Turn left (counter-clockwise).
pub const LEFT: usize = 1;
/// Turn right.
pub const RIGHT: usize = 2;
/// Stop.
pub const STOP: usize = 3;

/// The distance (m) to a marker whose blob's vertical position is `y` (the
/// feature `3c + 1`): the camera sees the panel's centre `atan(0.07 / d)`
/// above its axis, whatever the angle. Noise clamps `y` to `[0, 1]`, so
/// that distances under 0.169 m read as 0.169; `y ≥ 0.5` is infinitely far.
pub fn marker_distance(y: f32) -> f32 {
    let elevation = (0.5 - y) * FOV.1;
    if elevation <= 0.0 {
        f32::INFINITY
    } else {
        (PANEL.2 - CAMERA_HEIGHT) / elevation.tan()
    }
}

/// Red (the root), green (terminal A), blue (terminal B).
pub const COLOURS: [&str; 3] = ["red", "green", "blue"];
/// Index of the first QR feature; digit `d` is feature `QR + d`.
pub const QR: usize = 9;

/// A coloured panel on a wall.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Marker {
    /// Centre on the wall.
    pub centre: (f32, f32),
    /// Unit normal, into the room.
    pub normal: (f32, f32),
}

/// The root, terminal A and terminal B, in colour order.
pub(crate) const MARKERS: [Marker; 3] = [
    Marker { centre: (0.0, 1.5), normal: (1.0, 0.0) },
    Marker { centre: (4.0, 0.6), normal: (-1.0, 0.0) },
    Marker { centre: (4.0, 2.4), normal: (-1.0, 0.0) },
];

/// Wall segments: the four sides, then the wall between the terminals.
const WALLS: [((f32, f32), (f32, f32)); 5] = [
    ((0.0, 0.0), (4.0, 0.0)),
    ((4.0, 0.0), (4.0, 3.0)),
    ((4.0, 3.0), (0.0, 3.0)),
    ((0.0, 3.0), (0.0, 0.0)),
    ((3.0, 1.5), (4.0, 1.5)),
];
/// Walls that can hide a marker (the sides cannot: the room is convex and
/// the markers are on them).
const INNER_WALLS: std::ops::Range<usize> = 4..5;

/// The robot's pose: position (m) and heading (rad, 0 along +x).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Pose {
    /// x (m).
    pub x: f32,
    /// y (m).
    pub y: f32,
    /// Heading (rad).
    pub theta: f32,
}

/// The Khepera environment.
#[derive(Clone, Debug)]
pub struct Khepera {
    pub(super) config: KheperaConfig,
    pub(super) pose: Pose,
    objects: [u32; 2],
    emptyings_left: u32,
    /// The marker being visited and the digit it shows during the visit.
    visit: Option<(usize, usize)>,
    pub(super) collided: bool,
    t: usize,
    pub(super) done: bool,
}

impl Khepera {
    /// A new environment.
    pub fn new(config: KheperaConfig) -> Khepera {
        Khepera {
            config,
            pose: Pose { x: 1.0, y: 1.5, theta: 0.0 },
            objects: [0, 0],
            emptyings_left: 0,
            visit: None,
            collided: false,
            t: 0,
            done: true,
        }
    }

    /// The robot's pose (its [`Scene::pose`] is the drawn copy).
    #[cfg(test)]
    pub(crate) fn pose(&self) -> Pose {
        self.pose
    }

    /// Objects left in terminals (A, B).
    pub fn objects(&self) -> [u32; 2] {
        self.objects
    }

    /// Emptyings before the end.
    pub fn emptyings_left(&self) -> u32 {
        self.emptyings_left
    }

    /// Whether the last step ended in contact with a wall.
    pub fn collided(&self) -> bool {
        self.collided
    }

    /// Places the robot and sets the task's state, then writes what it sees
    /// (for tests and option sweeps). A marker whose QR code is readable from
    /// `pose` counts as being visited, without reward.
    pub(crate) fn set_state(
        &mut self,
        pose: Pose,
        objects: [u32; 2],
        emptyings_left: u32,
        observation: &mut Observation,
    ) {
        self.pose = pose;
        self.objects = objects;
        self.emptyings_left = emptyings_left;
        let heading = self.heading();
        self.visit = self.readable(heading).map(|m| (m, self.digit(m)));
        self.collided = false;
        self.t = 0;
        self.done = false;
        self.observe(None, heading, self.visit.map(|v| v.0), observation);
    }

    /// Whether a disc of the robot's radius at (x, y) is clear of walls.
    pub fn is_free(x: f32, y: f32) -> bool {
        WALLS.iter().all(|&(a, b)| distance_to_segment((x, y), a, b) >= RADIUS)
    }

    /// Whether marker `m` can be seen from `p` with some heading: in front of
    /// its panel, with no wall between.
    pub fn in_sight(p: (f32, f32), m: usize) -> bool {
        let c = MARKERS[m].centre;
        let n = MARKERS[m].normal;
        (p.0 - c.0) * n.0 + (p.1 - c.1) * n.1 > 0.0 && !hidden(p, c)
    }

    /// The digit marker `m` shows now.
    fn digit(&self, m: usize) -> usize {
        match m {
            0 => 1,
            t if self.objects[t - 1] > 0 => 1,
            _ => 2,
        }
    }

    /// The marker whose QR code is readable from the current pose, if any.
    fn readable(&self, (hx, hy): (f32, f32)) -> Option<usize> {
        let p = (self.pose.x, self.pose.y);
        MARKERS.iter().position(|m| {
            let d = (m.centre.0 - p.0, m.centre.1 - p.1);
            let dist = (d.0 * d.0 + d.1 * d.1).sqrt();
            if dist > QR_RANGE || dist == 0.0 {
                return false;
            }
            let (ux, uy) = (d.0 / dist, d.1 / dist);
            // Off the camera's axis, or seen too obliquely.
            (ux * hx + uy * hy) >= QR_COS_ANGLE
                && -(ux * m.normal.0 + uy * m.normal.1) >= QR_COS_INCIDENCE
                && !hidden(p, m.centre)
        })
    }

    /// Writes the camera's features; `noise` is the RNG when noise applies.
    /// The unit vector of the heading: computed once a step, for the camera
    /// and the QR codes.
    fn heading(&self) -> (f32, f32) {
        let (s, c) = self.pose.theta.sin_cos();
        (c, s)
    }

    /// `heading` is [`Self::heading`] and `readable` [`Self::readable`] at
    /// the current pose.
    fn observe(
        &self,
        rng: Option<&mut Rng>,
        (hx, hy): (f32, f32),
        readable: Option<usize>,
        observation: &mut Observation,
    ) {
        let f = &mut observation.features;
        f.fill(0.0);
        let p = (self.pose.x, self.pose.y);
        for (c, m) in MARKERS.iter().enumerate() {
            let tangent = (-m.normal.1, m.normal.0);
            let mut visible = 0;
            let mut bearing_sum = 0.0;
            for i in 0..SAMPLES {
                let s = PANEL.0 * (i as f32 / (SAMPLES - 1) as f32 - 0.5);
                let q = (m.centre.0 + s * tangent.0, m.centre.1 + s * tangent.1);
                let d = (q.0 - p.0, q.1 - p.1);
                if d.0 * m.normal.0 + d.1 * m.normal.1 >= 0.0 {
                    continue; // behind the panel
                }
                // In the field of view by the tangent of the half angle: an
                // arctangent only for the points that are in view.
                let along = hx * d.0 + hy * d.1;
                let across = hx * d.1 - hy * d.0;
                if along <= 0.0 || across.abs() > TAN_HALF_FOV * along || hidden(p, q) {
                    continue;
                }
                visible += 1;
                bearing_sum += across.atan2(along);
            }
            if visible == 0 {
                continue;
            }
            let d = (m.centre.0 - p.0, m.centre.1 - p.1);
            let dist = (d.0 * d.0 + d.1 * d.1).sqrt().max(1e-3);
            let cos_incidence = -(d.0 * m.normal.0 + d.1 * m.normal.1) / dist;
            let width = 2.0 * (PANEL.0 * cos_incidence / (2.0 * dist)).atan() / FOV.0;
            let height = 2.0 * (PANEL.1 / (2.0 * dist)).atan() / FOV.1;
            let elevation = (PANEL.2 - CAMERA_HEIGHT).atan2(dist);
            f[3 * c] = 0.5 - bearing_sum / visible as f32 / FOV.0;
            f[3 * c + 1] = 0.5 - elevation / FOV.1;
            f[3 * c + 2] = (width * height * visible as f32 / SAMPLES as f32).min(1.0);
        }
        if let Some(rng) = rng {
            let sigma = self.config.observation_noise;
            if sigma > 0.0 {
                let mut normal = Normals::default();
                for c in 0..3 {
                    if f[3 * c + 2] > 0.0 {
                        f[3 * c] = (f[3 * c] + sigma * normal.next(rng)).clamp(0.0, 1.0);
                        f[3 * c + 1] = (f[3 * c + 1] + sigma * normal.next(rng)).clamp(0.0, 1.0);
                        f[3 * c + 2] = (f[3 * c + 2] * (1.0 + sigma * normal.next(rng))).clamp(1e-6, 1.0);
                    }
                }
            }
        }
        let readable = readable.and_then(|m| self.visit.filter(|v| v.0 == m)).map(|(_, digit)| digit);
        if let Some(digit) = readable {
            f[QR + digit] = 1.0;
        }
        observation.index = Some(readable.map_or(0, |d| d + 1));
    }

    /// Moves the robot by one action, then pushes it out of walls.
    fn drive(&mut self, action: usize, rng: &mut Rng) {
        let sigma = self.config.motion_noise;
        let (scale, drift) = if action == STOP || sigma == 0.0 {
            (1.0, 0.0)
        } else {
            let mut normal = Normals::default();
            (1.0 + sigma * normal.next(rng), sigma * TURN_STEP * normal.next(rng))
        };
        let pose = &mut self.pose;
        match action {
            FORWARD => {
                let (s, c) = pose.theta.sin_cos();
                pose.x += FORWARD_STEP * scale * c;
                pose.y += FORWARD_STEP * scale * s;
            }
            LEFT => pose.theta += TURN_STEP * scale,
            RIGHT => pose.theta -= TURN_STEP * scale,
            _ => {}
        }
        pose.theta = wrap(pose.theta + drift);
        self.collided = settle(pose);
    }

    /// The rest of a step once the robot has moved (shared with
    /// [`crate::envs::KheperaContinuous`]): the contact's cost, the visit's
    /// end, an arrival's reward and refill, the time cost, the time limit,
    /// then the observation. `sharp`: whether the camera can read QR codes
    /// (the continuous robot's blur when moving fast; always for the
    /// discrete one). Counts the step.
    pub(super) fn conclude(&mut self, rng: &mut Rng, sharp: bool, observation: &mut Observation) -> Step {
        self.t += 1;
        let mut reward = if self.collided { self.config.collision_reward } else { 0.0 };
        let mut terminated = false;
        if let Some((m, _)) = self.visit {
            let c = MARKERS[m].centre;
            if ((self.pose.x - c.0).powi(2) + (self.pose.y - c.1).powi(2)).sqrt() > VISIT_EXIT {
                self.visit = None;
            }
        }
        let heading = self.heading();
        let readable = if sharp { self.readable(heading) } else { None };
        if self.visit.is_none() {
            if let Some(m) = readable {
                // Arrival: the digit is the state on arrival, kept for the visit.
                self.visit = Some((m, self.digit(m)));
                if m > 0 {
                    let here = m - 1;
                    if self.objects[here] > 0 {
                        self.objects[here] -= 1;
                        reward += 2.0;
                    } else {
                        self.objects[1 - here] = rng.random_range(2..=4);
                        self.emptyings_left = self.emptyings_left.saturating_sub(1);
                        reward -= 2.0;
                        terminated = self.emptyings_left == 0;
                    }
                }
            }
        }
        let time = self.config.time_reward();
        if time != 0.0 {
            reward += time;
        }
        let truncated = !terminated && self.t >= self.config.max_steps;
        self.done = terminated || truncated;
        self.observe(Some(rng), heading, readable, observation);
        Step { reward, terminated, truncated }
    }
}

/// Pushes a robot at `pose` out of every wall it overlaps (it slides along
/// them); returns whether it was in contact with one.
pub(super) fn settle(pose: &mut Pose) -> bool {
    let mut collided = false;
    // Two passes settle a corner, where two walls push.
    for _ in 0..2 {
        for &(a, b) in &WALLS {
            let q = closest_on_segment((pose.x, pose.y), a, b);
            let (dx, dy) = (pose.x - q.0, pose.y - q.1);
            let d = (dx * dx + dy * dy).sqrt();
            if d < RADIUS && d > 0.0 {
                pose.x = q.0 + dx / d * RADIUS;
                pose.y = q.1 + dy / d * RADIUS;
                collided = true;
            }
        }
    }
    collided
}

/// Standard normal samples, two per Box–Muller draw.
#[derive(Default)]
pub(super) struct Normals {
    spare: Option<f32>,
}

impl Normals {
    pub(super) fn next(&mut self, rng: &mut Rng) -> f32 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        let u1 = rng.random::<f32>().max(f32::MIN_POSITIVE);
        let u2 = rng.random::<f32>();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (std::f32::consts::TAU * u2).sin_cos();
        self.spare = Some(r * s);
        r * c
    }
}

/// An angle in (−π, π].
pub(super) fn wrap(a: f32) -> f32 {
    use std::f32::consts::{PI, TAU};
    let a = a % TAU;
    if a > PI {
        a - TAU
    } else if a <= -PI {
        a + TAU
    } else {
        a
    }
}

fn closest_on_segment(p: (f32, f32), a: (f32, f32), b: (f32, f32)) -> (f32, f32) {
    let ab = (b.0 - a.0, b.1 - a.1);
    let t = (((p.0 - a.0) * ab.0 + (p.1 - a.1) * ab.1) / (ab.0 * ab.0 + ab.1 * ab.1)).clamp(0.0, 1.0);
    (a.0 + t * ab.0, a.1 + t * ab.1)
}

fn distance_to_segment(p: (f32, f32), a: (f32, f32), b: (f32, f32)) -> f32 {
    let q = closest_on_segment(p, a, b);
    ((p.0 - q.0).powi(2) + (p.1 - q.1).powi(2)).sqrt()
}

/// Whether an inner wall crosses the sight line from `p` to `q`.
fn hidden(p: (f32, f32), q: (f32, f32)) -> bool {
    WALLS[INNER_WALLS].iter().any(|&(a, b)| segments_cross(p, q, a, b))
}

fn segments_cross(p: (f32, f32), q: (f32, f32), a: (f32, f32), b: (f32, f32)) -> bool {
    let cross = |o: (f32, f32), u: (f32, f32), v: (f32, f32)| (u.0 - o.0) * (v.1 - o.1) - (u.1 - o.1) * (v.0 - o.0);
    let (d1, d2) = (cross(a, b, p), cross(a, b, q));
    let (d3, d4) = (cross(p, q, a), cross(p, q, b));
    d1 * d2 <= 0.0 && d3 * d4 <= 0.0 && !(d1 == 0.0 && d2 == 0.0)
}

/// The markers as drawn: red, green, blue.
const MARKER_COLOURS: [Colour; 3] = [[220, 30, 30], [30, 170, 50], [40, 80, 220]];

impl Scene for Khepera {
    fn layout(&self) -> Layout {
        let markers = MARKERS
            .iter()
            .zip(MARKER_COLOURS)
            .map(|(m, colour)| {
                let tangent = (-m.normal.1 * PANEL.0 / 2.0, m.normal.0 * PANEL.0 / 2.0);
                let segment = (
                    (m.centre.0 - tangent.0, m.centre.1 - tangent.1),
                    (m.centre.0 + tangent.0, m.centre.1 + tangent.1),
                );
                scene::Marker { segment, colour }
            })
            .collect();
        // Arrivals: +2 at a full terminal, −2 at an empty one.
        let rewards = vec![
            RewardMark { when: Beyond::Above(1.0), colour: [0, 120, 0], label: "+2 (full)".into() },
            RewardMark { when: Beyond::Below(-1.0), colour: [200, 0, 0], label: "−2 (empty)".into() },
        ];
        Layout { arena: ARENA, walls: WALLS.to_vec(), markers, agent_radius: RADIUS, rewards }
    }
    fn pose(&self) -> scene::Pose {
        scene::Pose { x: self.pose.x, y: self.pose.y, heading: self.pose.theta }
    }
}

impl Environment for Khepera {
    fn name(&self) -> &'static str {
        "khepera"
    }
    fn scene(&self) -> Option<&dyn Scene> {
        Some(self)
    }
    fn n_features(&self) -> usize {
        19
    }
    fn n_actions(&self) -> usize {
        4
    }
    fn n_observations(&self) -> Option<usize> {
        None
    }

    fn observation_label(&self, index: usize) -> String {
        match index {
            0 => "no QR".into(),
            d => format!("QR {}", d - 1),
        }
    }
    fn action_label(&self, action: usize) -> String {
        ["forward", "left", "right", "stop"].get(action).unwrap_or(&"?").to_string()
    }

    fn reset(&mut self, rng: &mut Rng, observation: &mut Observation) {
        let a = rng.random_range(2..=4);
        let b = match self.config.fill {
            Fill::Same => a,
            Fill::Independent => rng.random_range(2..=4),
        };
        let root = MARKERS[0];
        let pose = Pose {
            x: root.centre.0 + 0.25 + rng.random_range(-0.03..=0.03),
            y: root.centre.1 + rng.random_range(-0.03..=0.03),
            theta: wrap(std::f32::consts::PI + rng.random_range(-0.15..=0.15)),
        };
        self.set_state(pose, [a, b], rng.random_range(2..=3), observation);
        let heading = self.heading();
        self.observe(Some(rng), heading, self.readable(heading), observation);
    }

    fn step(&mut self, action: usize, rng: &mut Rng, observation: &mut Observation) -> Result<Step, EnvError> {
        if action >= 4 {
            return Err(EnvError::ActionOutOfRange { env: "khepera", action, n_actions: 4 });
        }
        if self.done {
            return Err(EnvError::EpisodeOver { env: "khepera" });
        }
        self.drive(action, rng);
        Ok(self.conclude(rng, true, observation))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn quiet() -> KheperaConfig {
        KheperaConfig { observation_noise: 0.0, motion_noise: 0.0, ..Default::default() }
    }

    fn at(env: &mut Khepera, x: f32, y: f32, theta: f32) -> Observation {
        let mut obs = Observation::for_env(env);
        env.set_state(Pose { x, y, theta }, [2, 2], 2, &mut obs);
        obs
    }

    #[test]
    fn the_camera_sees_what_geometry_says() {
        let mut env = Khepera::new(quiet());
        // In the middle of the room facing the root: red centred, nothing else.
        let obs = at(&mut env, 2.0, 1.5, std::f32::consts::PI);
        let f = &obs.features;
        assert!((f[0] - 0.5).abs() < 1e-5, "red centred: {}", f[0]);
        assert!(f[1] < 0.5, "the panel is above the camera: in the upper half");
        // 2 m away: width 2·atan(0.075)/60°, height 2·atan(0.05)/45°, all 5 samples.
        let expected = (2.0 * 0.075f32.atan() / FOV.0) * (2.0 * 0.05f32.atan() / FOV.1);
        assert!((f[2] - expected).abs() < 1e-6, "size {} against {expected}", f[2]);
        assert_eq!(&f[3..], &[0.0; 16], "green and blue are behind the robot, no QR");
        assert_eq!(obs.index, Some(0));
        // Facing +x from (2, 1.5): green is 26° right of the axis, blue 26° left.
        let obs = at(&mut env, 2.0, 1.5, 0.0);
        let bearing = (0.9f32 / 2.0).atan();
        // (The mean over the panel's samples, within 0.002 of the centre's.)
        assert!((obs.features[3] - (0.5 + bearing / FOV.0)).abs() < 2e-3, "green right of centre");
        assert!((obs.features[6] - (0.5 - bearing / FOV.0)).abs() < 2e-3, "blue left of centre");
        assert_eq!(obs.features[2], 0.0, "red is behind");
        // Turned 30° left: green leaves the view.
        let obs = at(&mut env, 2.0, 1.5, 0.6);
        assert_eq!(obs.features[5], 0.0);
        assert!(obs.features[8] > 0.0);
    }

    #[test]
    fn constants_are_the_angles_they_name() {
        assert!((QR_COS_ANGLE - (FOV.0 / 2.0).cos()).abs() < 1e-7);
        assert!((TAN_HALF_FOV - (FOV.0 / 2.0).tan()).abs() < 1e-6);
    }

    #[test]
    fn the_centre_wall_hides_one_terminal_from_the_other() {
        let mut env = Khepera::new(quiet());
        // In the green bay, facing up at the blue terminal's side: hidden.
        let obs = at(&mut env, 3.5, 0.8, std::f32::consts::FRAC_PI_2);
        assert_eq!(obs.features[8], 0.0, "blue is behind the wall");
        // From the room's middle it is seen.
        let obs = at(&mut env, 1.0, 2.4, 0.0);
        assert!(obs.features[8] > 0.0);
    }

    #[test]
    fn qr_codes_are_read_only_close_and_facing() {
        let mut env = Khepera::new(quiet());
        // 0.25 m in front of the green terminal, facing it: digit 1 (full).
        let obs = at(&mut env, 3.75, 0.6, 0.0);
        assert_eq!(obs.features[QR + 1], 1.0);
        assert_eq!(obs.index, Some(2));
        // Facing away: nothing to read, though the distance is the same.
        let obs = at(&mut env, 3.75, 0.6, std::f32::consts::PI);
        assert_eq!(&obs.features[QR..], &[0.0; 10]);
        // Too far: 0.5 m.
        let obs = at(&mut env, 3.5, 0.6, 0.0);
        assert_eq!(&obs.features[QR..], &[0.0; 10]);
        // An empty terminal shows 2.
        let mut obs = Observation::for_env(&env);
        env.set_state(Pose { x: 3.75, y: 2.4, theta: 0.0 }, [2, 0], 2, &mut obs);
        assert_eq!(obs.features[QR + 2], 1.0);
    }

    #[test]
    fn walls_cannot_be_passed_and_contact_costs() {
        let mut env = Khepera::new(quiet());
        let mut rng = Rng::seed_from_u64(0);
        let mut obs = at(&mut env, 2.0, 0.2, -std::f32::consts::FRAC_PI_2);
        let mut touched = 0;
        for _ in 0..20 {
            let s = env.step(FORWARD, &mut rng, &mut obs).unwrap();
            assert!(env.pose().y >= RADIUS - 1e-5, "inside the bottom wall: {:?}", env.pose());
            if env.collided() {
                assert_eq!(s.reward, -0.01);
                touched += 1;
            }
        }
        // (0.2 − 0.065) / 0.04 = 3.4: from the fourth step on, in contact.
        assert_eq!(touched, 17);
        // Heading into the centre wall's end at 17°: pushed under it, then
        // sliding along its underside, never through it.
        let mut obs = at(&mut env, 2.9, 1.46, 0.3);
        for _ in 0..10 {
            env.step(FORWARD, &mut rng, &mut obs).unwrap();
            let p = env.pose();
            assert!(Khepera::is_free(p.x, p.y + 1e-4) || Khepera::is_free(p.x, p.y - 1e-4), "{p:?}");
        }
        let p = env.pose();
        assert!(p.x > 3.2 && (p.y - (1.5 - RADIUS)).abs() < 1e-4, "slid along the wall: {p:?}");
    }

    /// Worked by hand, without noise: from (3.49, 0.6) facing the green
    /// terminal (2 objects), the 6th forward step is the first within 0.3 m
    /// (x = 3.73): arrival, +2, QR 1. Turning round (32 × 0.1 rad), driving
    /// 0.48 m away (beyond 0.6 m: the visit ends) and coming back gives +2
    /// again; the third arrival finds it empty: −2, QR 2, B refilled.
    #[test]
    fn hand_worked_arrivals() {
        let mut env = Khepera::new(quiet());
        let mut rng = Rng::seed_from_u64(0);
        let mut obs = Observation::for_env(&env);
        env.set_state(Pose { x: 3.49, y: 0.6, theta: 0.0 }, [2, 3], 2, &mut obs);
        let mut arrive = |env: &mut Khepera, obs: &mut Observation| {
            for i in 1..=20 {
                let s = env.step(FORWARD, &mut rng, obs).unwrap();
                if s.reward != 0.0 {
                    return (i, s.reward, obs.index, s.terminated);
                }
            }
            panic!("no arrival");
        };
        assert_eq!(arrive(&mut env, &mut obs), (6, 2.0, Some(2), false));
        assert_eq!(env.objects(), [1, 3]);
        let leave = |env: &mut Khepera, obs: &mut Observation| {
            let mut rng = Rng::seed_from_u64(1);
            for action in [[LEFT; 32].as_slice(), &[FORWARD; 12], &[RIGHT; 32]].concat() {
                let s = env.step(action, &mut rng, obs).unwrap();
                assert_eq!(s.reward, 0.0, "nothing happens while leaving");
            }
            assert!(env.visit.is_none(), "0.75 m away: the visit is over");
        };
        leave(&mut env, &mut obs);
        assert_eq!(arrive(&mut env, &mut obs), (12, 2.0, Some(2), false));
        assert_eq!(env.objects(), [0, 3]);
        leave(&mut env, &mut obs);
        assert_eq!(arrive(&mut env, &mut obs), (12, -2.0, Some(3), false));
        assert!((2..=4).contains(&env.objects()[1]));
        assert_eq!(env.emptyings_left(), 1);
        // While the visit lasts the digit stays 2, whatever happens.
        env.step(STOP, &mut rng, &mut obs).unwrap();
        assert_eq!(obs.features[QR + 2], 1.0);
    }

    #[test]
    fn same_seed_same_episode_and_noise_is_applied() {
        // From one pose (the middle, facing the root), one seed, one action
        // cycle: each noise on alone against both off.
        let run = |config: KheperaConfig, seed: u64| {
            let mut env = Khepera::new(config);
            let mut rng = Rng::seed_from_u64(seed);
            let mut obs = at(&mut env, 2.0, 1.5, std::f32::consts::PI);
            let (mut features, mut poses) = (vec![], vec![]);
            for t in 0..120 {
                env.step([FORWARD, LEFT, FORWARD, RIGHT][t % 4], &mut rng, &mut obs).unwrap();
                features.push(obs.features.clone());
                poses.push(env.pose());
            }
            (features, poses)
        };
        let sigma = 0.01;
        let seeing = KheperaConfig { observation_noise: sigma, ..quiet() };
        let moving = KheperaConfig { motion_noise: 0.02, ..quiet() };
        assert_eq!(run(KheperaConfig::default(), 3), run(KheperaConfig::default(), 3), "same seed, same episode");
        let (q_features, q_poses) = run(quiet(), 3);
        assert_eq!((q_features.clone(), q_poses.clone()), run(quiet(), 4), "without noise the seed does not matter");
        // Observation noise: the same path, every visible blob perturbed by
        // a few σ, hidden blobs and QR digits exact.
        let (features, poses) = run(seeing, 3);
        assert_eq!(poses, q_poses, "observation noise leaves the motion alone");
        let mut perturbed = 0;
        for (noisy, exact) in features.iter().zip(&q_features) {
            for c in 0..3 {
                if exact[3 * c + 2] == 0.0 {
                    assert_eq!(&noisy[3 * c..3 * c + 3], &exact[3 * c..3 * c + 3], "a hidden blob stays 0");
                    continue;
                }
                for k in 0..3 {
                    // Noisy entries are clamped to [0, 1]; noiseless ones
                    // are not (the y of a panel seen from very close is
                    // below 0).
                    let d = noisy[3 * c + k] - exact[3 * c + k].clamp(0.0, 1.0);
                    let bound = if k == 2 { 6.0 * sigma * exact[3 * c + 2] } else { 6.0 * sigma };
                    assert!(d.abs() <= bound + 1e-6, "blob {c} entry {k}: off by {d}: {noisy:?} against {exact:?}");
                    perturbed += (d != 0.0) as usize;
                }
            }
            assert_eq!(noisy[9..], exact[9..], "QR digits are exact");
        }
        assert!(perturbed > 100, "only {perturbed} noisy entries");
        // Motion noise: the path drifts from the noiseless one.
        let (_, poses) = run(moving, 3);
        let drift = poses.iter().zip(&q_poses).map(|(a, b)| (a.x - b.x).hypot(a.y - b.y)).fold(0.0f32, f32::max);
        assert!(drift > 1e-3 && drift < 0.5, "drift {drift} m");
        assert_ne!(poses[0], q_poses[0], "the first forward step is scaled by the noise");
    }

    /// `actions` and `time_reward` as an experiment file writes them: the
    /// time costs nothing by default for the discrete robot, −0.002 for the
    /// continuous one, what is set otherwise.
    #[test]
    fn actions_and_the_cost_of_time() {
        let c: KheperaConfig = toml::from_str("actions = \"continuous\"").unwrap();
        assert_eq!((c.actions, c.time_reward()), (KheperaActions::Continuous, -0.002));
        assert_eq!(KheperaConfig::default().time_reward(), 0.0);
        let e = toml::from_str::<KheperaConfig>("actions = \"wheels\"").unwrap_err();
        assert!(e.message().contains("unknown variant `wheels`, expected `discrete` or `continuous`"), "{e}");
        let nan = KheperaConfig { time_reward: Some(f32::NAN), ..Default::default() };
        assert_eq!(nan.check().unwrap_err().to_string(), "time_reward must be a number");
        // A discrete robot given a cost of time pays it on every step.
        let mut env = Khepera::new(KheperaConfig { time_reward: Some(-0.5), ..quiet() });
        let mut rng = Rng::seed_from_u64(0);
        let mut obs = at(&mut env, 2.0, 1.5, 0.0);
        assert_eq!(env.step(STOP, &mut rng, &mut obs).unwrap().reward, -0.5);
    }

    #[test]
    fn truncated_after_max_steps() {
        let mut env = Khepera::new(KheperaConfig { max_steps: 3, ..quiet() });
        let mut rng = Rng::seed_from_u64(0);
        let mut obs = Observation::for_env(&env);
        env.reset(&mut rng, &mut obs);
        assert_eq!(obs.index, Some(2), "the episode starts reading the root's 1");
        for _ in 0..1000 {
            env.reset(&mut rng, &mut obs);
            assert_eq!(obs.index, Some(2), "every start reads the root's QR code: {:?}", env.pose());
        }
        env.reset(&mut rng, &mut obs);
        for i in 0..3 {
            let s = env.step(STOP, &mut rng, &mut obs).unwrap();
            assert_eq!((s.truncated, s.terminated), (i == 2, false));
        }
        assert!(env.step(STOP, &mut rng, &mut obs).is_err());
        assert!(env.step(4, &mut rng, &mut obs).is_err());
    }
}
