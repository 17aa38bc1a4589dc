//! Khepera with continuous wheel speeds (issue 24): the arena, walls,
//! camera, QR codes, task and noise of [`crate::envs::Khepera`], driven by
//! two reals, the left and right wheel speeds, instead of four moves.
//!
//! **Actions.** `[left, right]` in m/s, each in `[−0.5, 0.5]` (the Khepera
//! III's top speed), [`wheel_bounds`]. The robot is a differential drive
//! with [`AXLE`] = 9 cm between the wheels and the discrete robot's control
//! period, [`DT`] = 0.25 s: forward speed `v = (l + r)/2`, turning rate
//! `ω = (r − l)/AXLE`, the pose moved along the arc of `(v, ω)` for `DT`.
//!
//! **Inertia.** A command is not reached at once: each wheel's speed moves
//! towards its command by at most [`GRIP`]` · DT` a step (0.08 m/s²: 2 cm/s a
//! step). The floor of the blue bay (`x > 3`, `y > 1.5`, behind the centre
//! wall) is slippery: [`SLIPPERY_GRIP`] (0.03 m/s², 0.75 cm/s a step). The
//! wheels' speeds, in units of the top speed, are the observation's
//! features 19 and 20 (the wheel encoders); features 0–18 are the discrete
//! robot's camera and QR code.
//!
//! **Noise.** Each wheel's realised speed is its speed times `1 +
//! motion_noise · N(0, 1)`: the motion's error grows with the speed.
//!
//! **Blur.** A QR code is read only when the robot is nearly still: `|v| ≤`
//! [`SHARP_SPEED`] (0.1 m/s) and `|ω| ≤` [`SHARP_TURN`] (0.5 rad/s), on top
//! of the discrete robot's rules (range, angle, walls). A fast pass by a
//! marker is no arrival.
//!
//! **Rewards.** The discrete task's (+2 at a full terminal, −2 at an empty
//! one, `collision_reward` for every step that ends in contact with a wall),
//! plus `time_reward` on every step (default [`TIME_REWARD`], −0.002).
//!
//! **The trade-off.** Driving faster saves time: a journey of 3.5 m at
//! 0.36 m/s takes about 13 steps less than at 0.23 m/s (0.026 of reward).
//! But the robot must arrive slowly enough to read the QR code, and it
//! sees the marker from only so far: the options brake when the marker
//! fills a tenth of the image (0.85 m away), and from a cruising speed `s`
//! stopping takes `s² / (2 · grip)` metres. Faster than about 0.36 m/s
//! (on the floor) or 0.23 m/s (in the blue bay) the robot hits the wall
//! under the marker and pushes against it, every step in contact costing
//! `collision_reward`, until its wheels have slowed down to read the code:
//! `(impact speed − 0.1) / (grip · DT)` steps, 13 for an impact at 0.2 m/s
//! in the blue bay. The best cruising speed is then interior (near the
//! fastest one that still stops in time) and differs by marker: one fixed
//! speed is too slow for the red and green markers or crashes into blue's
//! wall.
//!
//! **Start, end, limits.** As the discrete robot (start at the root, 2–4
//! objects, 2 or 3 emptyings to go, truncated after `max_steps`), wheels at
//! rest.

#[cfg(test)]
use super::khepera::Pose;
use super::khepera::{settle, wrap, Khepera, KheperaConfig, Normals};
use crate::action::{ActionError, Bounds, ContinuousEnvironment};
use crate::env::{Environment, Observation, Rng, Step};
use crate::scene::{self, Layout, Scene};

/// A wheel's top speed (m/s): the action box is `[−WHEEL_SPEED,
/// WHEEL_SPEED]²`.
pub const WHEEL_SPEED: f32 = 0.5;
/// Distance between the wheels (m).
pub const AXLE: f32 = 0.09;
/// The control period (s), the discrete robot's.
pub const DT: f32 = 0.25;
/// How fast a wheel's speed follows its command on the floor (m/s²).
pub const GRIP: f32 = 0.08;
/// The same in the blue bay, whose floor is slippery (m/s²).
pub const SLIPPERY_GRIP: f32 = 0.03;
/// Fastest forward speed at which a QR code can be read (m/s).
pub const SHARP_SPEED: f32 = 0.1;
/// Fastest turning rate at which a QR code can be read (rad/s).
pub const SHARP_TURN: f32 = 0.5;
/// The default reward of every step (`time_reward` unset), defined beside
/// the configuration that reads it.
pub use super::khepera::CONTINUOUS_TIME_REWARD as TIME_REWARD;
/// Index of the left wheel's speed among the features (the right's is next).
pub const WHEELS: usize = 19;
/// Features: the discrete robot's 19, then the two wheel speeds.
pub const N_FEATURES: usize = 21;

/// The box of wheel speeds, `[−0.5, 0.5]` m/s for each wheel.
pub fn wheel_bounds() -> Bounds {
    Bounds::new("khepera-continuous actions", vec![-WHEEL_SPEED; 2], vec![WHEEL_SPEED; 2]).expect("−0.5 ≤ 0.5")
}

/// Whether (x, y) is on the blue bay's slippery floor.
pub fn slippery(x: f32, y: f32) -> bool {
    x > 3.0 && y > 1.5
}

/// The Khepera robot on wheel speeds; see the module docs.
#[derive(Clone, Debug)]
pub struct KheperaContinuous {
    /// The arena, the task's state and the camera, shared with the
    /// discrete robot.
    world: Khepera,
    bounds: Bounds,
    /// Each wheel's speed now (m/s): left, right.
    wheels: [f32; 2],
}

impl KheperaContinuous {
    /// A new environment (`config.actions` is not read: this is the
    /// continuous robot whatever it says).
    pub fn new(config: KheperaConfig) -> KheperaContinuous {
        KheperaContinuous { world: Khepera::new(config), bounds: wheel_bounds(), wheels: [0.0; 2] }
    }

    /// The task's state and camera (objects, emptyings, contact).
    pub fn world(&self) -> &Khepera {
        &self.world
    }

    /// Each wheel's speed now (m/s).
    pub fn wheels(&self) -> [f32; 2] {
        self.wheels
    }

    /// Forward speed (m/s) and turning rate (rad/s) of the wheels now.
    pub fn velocity(&self) -> (f32, f32) {
        let [l, r] = self.wheels;
        (0.5 * (l + r), (r - l) / AXLE)
    }

    /// Places the robot, its wheels and the task's state (for tests and
    /// sweeps; see [`Khepera::set_state`]), and writes what it sees.
    #[cfg(test)]
    pub(crate) fn set_state(
        &mut self,
        pose: Pose,
        wheels: [f32; 2],
        objects: [u32; 2],
        emptyings_left: u32,
        observation: &mut Observation,
    ) {
        self.wheels = wheels;
        self.world.set_state(pose, objects, emptyings_left, observation);
        self.write_wheels(observation);
    }

    #[cfg(test)]
    pub(crate) fn pose(&self) -> Pose {
        self.world.pose
    }

    fn write_wheels(&self, observation: &mut Observation) {
        observation.features[WHEELS] = self.wheels[0] / WHEEL_SPEED;
        observation.features[WHEELS + 1] = self.wheels[1] / WHEEL_SPEED;
    }

    /// The wheels follow `command` as the floor lets them, then the robot
    /// moves along the arc of their noisy speeds and is pushed out of walls.
    fn drive(&mut self, command: &[f32], rng: &mut Rng) {
        let pose = &mut self.world.pose;
        let grip = if slippery(pose.x, pose.y) { SLIPPERY_GRIP } else { GRIP } * DT;
        for (w, &c) in self.wheels.iter_mut().zip(command) {
            *w += (c - *w).clamp(-grip, grip);
        }
        let sigma = self.world.config.motion_noise;
        let [mut l, mut r] = self.wheels;
        if sigma > 0.0 {
            let mut normal = Normals::default();
            l *= 1.0 + sigma * normal.next(rng);
            r *= 1.0 + sigma * normal.next(rng);
        }
        let (v, omega) = (0.5 * (l + r), (r - l) / AXLE);
        let turn = omega * DT;
        if turn.abs() < 1e-6 {
            let (s, c) = pose.theta.sin_cos();
            pose.x += v * DT * c;
            pose.y += v * DT * s;
        } else {
            // Along the arc of radius v / ω.
            let radius = v / omega;
            let (s0, c0) = pose.theta.sin_cos();
            let (s1, c1) = (pose.theta + turn).sin_cos();
            pose.x += radius * (s1 - s0);
            pose.y += radius * (c0 - c1);
        }
        pose.theta = wrap(pose.theta + turn);
        self.world.collided = settle(pose);
    }
}

impl Scene for KheperaContinuous {
    fn layout(&self) -> Layout {
        self.world.layout()
    }
    fn pose(&self) -> scene::Pose {
        Scene::pose(&self.world)
    }
}

impl ContinuousEnvironment for KheperaContinuous {
    fn name(&self) -> &'static str {
        "khepera-continuous"
    }
    fn scene(&self) -> Option<&dyn Scene> {
        Some(self)
    }
    fn n_features(&self) -> usize {
        N_FEATURES
    }
    fn n_observations(&self) -> Option<usize> {
        None
    }
    fn action_bounds(&self) -> &Bounds {
        &self.bounds
    }

    fn reset(&mut self, rng: &mut Rng, observation: &mut Observation) {
        self.wheels = [0.0; 2];
        self.world.reset(rng, observation);
        self.write_wheels(observation);
    }

    fn step(&mut self, action: &[f32], rng: &mut Rng, observation: &mut Observation) -> Result<Step, ActionError> {
        if !self.bounds.contains(action) {
            return Err(ActionError::out_of_bounds(self.name(), action, &self.bounds));
        }
        if self.world.done {
            return Err(ActionError::EpisodeOver { env: self.name() });
        }
        self.drive(action, rng);
        let (v, omega) = self.velocity();
        let sharp = v.abs() <= SHARP_SPEED && omega.abs() <= SHARP_TURN;
        let step = self.world.conclude(rng, sharp, observation);
        self.write_wheels(observation);
        Ok(step)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::envs::khepera::QR;
    use crate::envs::KheperaActions;
    use rand::SeedableRng;

    fn quiet() -> KheperaConfig {
        KheperaConfig {
            observation_noise: 0.0,
            motion_noise: 0.0,
            actions: KheperaActions::Continuous,
            ..Default::default()
        }
    }

    fn obs() -> Observation {
        Observation { features: vec![0.0; N_FEATURES], index: None }
    }

    fn at(env: &mut KheperaContinuous, x: f32, y: f32, theta: f32, wheels: [f32; 2]) -> Observation {
        let mut o = obs();
        env.set_state(Pose { x, y, theta }, wheels, [2, 2], 2, &mut o);
        o
    }

    fn close(a: f32, b: f32) -> bool {
        (a - b).abs() < 1e-5
    }

    /// From rest, a command of 0.2 m/s on both wheels: the wheels gain
    /// 0.08 m/s² · 0.25 s = 0.02 m/s a step, and the robot moves 0.25 s at
    /// each step's speed: 5 mm, then 10 mm. Each step costs the time, −0.002.
    #[test]
    fn wheels_follow_the_command_as_the_floor_lets_them() {
        let mut env = KheperaContinuous::new(quiet());
        let mut rng = Rng::seed_from_u64(0);
        let mut o = at(&mut env, 1.0, 1.5, 0.0, [0.0; 2]);
        let s = env.step(&[0.2, 0.2], &mut rng, &mut o).unwrap();
        assert_eq!(s, Step { reward: -0.002, terminated: false, truncated: false });
        assert!(close(env.wheels()[0], 0.02) && close(env.pose().x, 1.005), "{:?} {:?}", env.wheels(), env.pose());
        env.step(&[0.2, 0.2], &mut rng, &mut o).unwrap();
        assert!(close(env.pose().x, 1.015) && env.pose().y == 1.5 && env.pose().theta == 0.0);
        assert!(close(o.features[WHEELS], 0.04 / 0.5) && close(o.features[WHEELS + 1], 0.08));
        // In the blue bay the floor is slippery: 0.03 · 0.25 = 0.0075 m/s a step.
        let mut o = at(&mut env, 3.5, 2.0, 0.0, [0.0; 2]);
        env.step(&[0.2, -0.2], &mut rng, &mut o).unwrap();
        assert!(close(env.wheels()[0], 0.0075) && close(env.wheels()[1], -0.0075), "{:?}", env.wheels());
        // Braking is as slow as speeding up.
        let mut o = at(&mut env, 1.0, 1.5, 0.0, [0.3, 0.3]);
        env.step(&[0.0, 0.0], &mut rng, &mut o).unwrap();
        assert!(close(env.wheels()[0], 0.28));
    }

    /// Wheels at (0.1, 0.2) m/s: v = 0.15 m/s, ω = 0.1 / 0.09 = 1.111 rad/s,
    /// a turn of 0.2778 rad along a circle of radius v/ω = 0.135 m: from
    /// (1, 1.5) facing +x, dx = 0.135 sin 0.2778 = 0.037020 and dy = 0.135 (1
    /// − cos 0.2778) = 0.005175.
    #[test]
    fn the_robot_moves_along_the_arc_of_its_wheels() {
        let mut env = KheperaContinuous::new(quiet());
        let mut rng = Rng::seed_from_u64(0);
        let mut o = at(&mut env, 1.0, 1.5, 0.0, [0.1, 0.2]);
        env.step(&[0.1, 0.2], &mut rng, &mut o).unwrap();
        let p = env.pose();
        assert!(close(p.x, 1.037_02) && close(p.y, 1.505175) && close(p.theta, 0.277778), "{p:?}");
        assert_eq!(env.velocity().0, 0.15);
    }

    /// Against the bottom wall at 0.2 m/s: pushed back out to the radius,
    /// the contact costing −0.01 on top of the time.
    #[test]
    fn a_collision_costs() {
        let mut env = KheperaContinuous::new(quiet());
        let mut rng = Rng::seed_from_u64(0);
        let mut o = at(&mut env, 2.0, 0.1, -std::f32::consts::FRAC_PI_2, [0.2, 0.2]);
        let s = env.step(&[0.2, 0.2], &mut rng, &mut o).unwrap();
        assert!(env.world().collided());
        assert!(close(env.pose().y, 0.065), "{:?}", env.pose());
        assert_eq!(s.reward, -0.01 + -0.002);
        // With the time's cost set to 0, the contact alone.
        let mut env = KheperaContinuous::new(KheperaConfig { time_reward: Some(0.0), ..quiet() });
        let mut o = at(&mut env, 2.0, 0.1, -std::f32::consts::FRAC_PI_2, [0.2, 0.2]);
        assert_eq!(env.step(&[0.2, 0.2], &mut rng, &mut o).unwrap().reward, -0.01);
    }

    /// 0.31 m in front of the green terminal, facing it at 0.19 m/s, braking:
    /// speeds 0.17, 0.15, 0.13, 0.11 are too fast to read its code (no
    /// arrival, no QR feature, though in range); at 0.09 it is read: +2.
    #[test]
    fn a_qr_code_is_read_only_slowly() {
        let mut env = KheperaContinuous::new(quiet());
        let mut rng = Rng::seed_from_u64(0);
        let mut o = at(&mut env, 3.69, 0.6, 0.0, [0.19, 0.19]);
        for k in 1..=4 {
            let s = env.step(&[0.0, 0.0], &mut rng, &mut o).unwrap();
            assert_eq!(s.reward, -0.002, "step {k}");
            assert_eq!(&o.features[QR..QR + 10], &[0.0; 10], "blurred at step {k}");
            assert_eq!(o.index, Some(0));
        }
        assert!(env.pose().x > 3.75, "within 0.25 m of the marker: {:?}", env.pose());
        let s = env.step(&[0.0, 0.0], &mut rng, &mut o).unwrap();
        assert_eq!(s.reward, 2.0 + -0.002);
        assert_eq!((o.features[QR + 1], o.index), (1.0, Some(2)));
        assert_eq!(env.world().objects(), [1, 2]);
        assert!(close(env.pose().x, 3.69 + 0.25 * (0.17 + 0.15 + 0.13 + 0.11 + 0.09)));
        assert!(close(o.features[WHEELS], 0.09 / 0.5));
    }

    /// Actions outside the box or of the wrong length, and steps after the
    /// end, are refused with the box in the message.
    #[test]
    fn bad_actions_are_refused() {
        let mut env = KheperaContinuous::new(KheperaConfig { max_steps: 2, ..quiet() });
        let mut rng = Rng::seed_from_u64(0);
        let mut o = obs();
        env.reset(&mut rng, &mut o);
        assert_eq!((o.index, env.wheels()), (Some(2), [0.0; 2]), "starts reading the root's code, at rest");
        let e = env.step(&[0.6, 0.0], &mut rng, &mut o).unwrap_err();
        assert_eq!(
            e.to_string(),
            "khepera-continuous: action [0.6, 0.0] is not in its box (low [-0.5, -0.5], high [0.5, 0.5])"
        );
        assert!(env.step(&[0.1], &mut rng, &mut o).is_err());
        assert!(env.step(&[f32::NAN, 0.0], &mut rng, &mut o).is_err());
        assert!(!env.step(&[0.5, -0.5], &mut rng, &mut o).unwrap().done());
        assert!(env.step(&[0.0, 0.0], &mut rng, &mut o).unwrap().truncated);
        let e = env.step(&[0.0, 0.0], &mut rng, &mut o).unwrap_err();
        assert_eq!(e, ActionError::EpisodeOver { env: "khepera-continuous" });
    }

    /// Motion noise scales each wheel's speed: none at rest, more the faster.
    #[test]
    fn motion_noise_grows_with_speed() {
        let spread = |speed: f32| {
            let config = KheperaConfig { motion_noise: 0.05, ..quiet() };
            let mut env = KheperaContinuous::new(config);
            let mut rng = Rng::seed_from_u64(5);
            let mut xs = vec![];
            for _ in 0..200 {
                let mut o = at(&mut env, 1.0, 1.5, 0.0, [speed; 2]);
                env.step(&[speed, speed], &mut rng, &mut o).unwrap();
                xs.push(env.pose().x);
            }
            let mean = xs.iter().sum::<f32>() / xs.len() as f32;
            (xs.iter().map(|x| (x - mean).powi(2)).sum::<f32>() / xs.len() as f32).sqrt()
        };
        assert_eq!(spread(0.0), 0.0);
        let (slow, fast) = (spread(0.1), spread(0.4));
        // σ of the step 0.25 s · v · 0.05 / √2 (the mean of two wheels): 0.00088 and 0.0035.
        assert!((slow / 0.000884 - 1.0).abs() < 0.2 && (fast / slow - 4.0).abs() < 0.4, "{slow} {fast}");
    }

    #[test]
    fn it_is_drawn_as_the_discrete_robot() {
        let mut env = KheperaContinuous::new(quiet());
        at(&mut env, 1.0, 1.2, 0.5, [0.0; 2]);
        assert_eq!(env.layout(), Khepera::new(quiet()).layout());
        assert_eq!(Scene::pose(&env), scene::Pose { x: 1.0, y: 1.2, heading: 0.5 });
    }
}
