//! `ooi render`: a top-down picture of one Khepera episode, the robot's
//! path coloured by the option that drove it.
//!
//! What is drawn is what the environment describes of itself as a
//! [`Scene`]: its arena, walls and markers, the agent's size and pose, the
//! rewards worth marking. This module knows no environment's internals; an
//! environment without a scene cannot be rendered.
//!
//! The episode is *replayed*, not stored: run `k` of an agent is trained
//! again from its seed ([`super::run_seed`]) up to episode `N`, which is
//! recorded. Training is deterministic, so this is exactly the episode `N` of
//! that run in the results directory (its return is checked against the
//! run's CSV when there is one). From an experiment without results, the
//! same replay shows what `ooi run` would do.

use super::plot::register_font;
use super::results::{write_atomic, IoError, Loaded, ResultsError};
use super::runner::{new_cacla, new_learner, run_seed};
use super::schema::{Experiment, ExperimentError};
use crate::action::{ActionError, ContinuousEnvironment};
use crate::env::{EnvError, Environment, Observation, Step};
use crate::scene::{Layout, Pose, Scene};
use crate::Rng;
use plotters::coord::{cartesian::Cartesian2d, types::RangedCoordf32};
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// Why an episode could not be replayed or drawn.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RenderError {
    /// The experiment's environment describes no [`Scene`].
    #[error("`{experiment}` is not a khepera experiment: only the robot's arena can be rendered")]
    NoScene {
        /// The experiment's name.
        experiment: String,
    },
    /// The experiment has no agent of that name.
    #[error("unknown agent `{agent}`; the experiment has: {known}")]
    UnknownAgent {
        /// The name asked for.
        agent: String,
        /// The experiment's agents, comma-separated.
        known: String,
    },
    /// Training or the recorded episode failed.
    #[error("agent `{agent}`, run {run}: {source}")]
    Learn {
        /// The agent.
        agent: String,
        /// The run.
        run: usize,
        /// The cause.
        source: crate::LearnError,
    },
    /// The results directory could not be read.
    #[error(transparent)]
    Results(#[from] ResultsError),
    /// The results directory's `experiment.toml` could not be read.
    #[error("{}: {source}", .path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The experiment is not valid.
    #[error(transparent)]
    Experiment(#[from] ExperimentError),
    /// A picture would overwrite a file.
    #[error("{} exists; finished files are never overwritten (pass another --out)", .0.display())]
    Exists(PathBuf),
    /// The drawing library failed (its message, as it gives it).
    #[error("drawing the arena: {0}")]
    Draw(String),
    /// The run's weights file contradicts the agent the experiment builds:
    /// the results are not of this experiment.
    #[error("{}: {source}", .path.display())]
    Weights {
        /// The weights file.
        path: PathBuf,
        /// The field and both values.
        source: super::results::WeightsError,
    },
    /// The GIF could not be started (the drawing library's message).
    #[error("{}: {detail}", .path.display())]
    Gif {
        /// The temporary GIF.
        path: PathBuf,
        /// What the library said.
        detail: String,
    },
    /// The SVG could not be written.
    #[error(transparent)]
    Write(#[from] IoError),
    /// A finished picture could not be renamed into place.
    #[error("{}: could not rename into place: {source}", .path.display())]
    Rename {
        /// The picture.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
}

/// One recorded episode.
#[derive(Clone, Debug)]
pub struct Trajectory {
    /// What does not move: the arena, its walls and markers.
    pub layout: Layout,
    /// The robot's pose at the start and after every step.
    pub poses: Vec<Pose>,
    /// The option of every step.
    pub options: Vec<usize>,
    /// The reward of every step.
    pub rewards: Vec<f32>,
    /// Names of the agent's options.
    pub option_names: Vec<String>,
}

/// Records the robot's poses and rewards while the learner acts.
struct Recorder<'a> {
    env: &'a mut dyn Environment,
    poses: Vec<Pose>,
    rewards: Vec<f32>,
}

impl Environment for Recorder<'_> {
    fn name(&self) -> &'static str {
        self.env.name()
    }
    fn n_features(&self) -> usize {
        self.env.n_features()
    }
    fn n_actions(&self) -> usize {
        self.env.n_actions()
    }
    fn n_observations(&self) -> Option<usize> {
        self.env.n_observations()
    }
    fn reset(&mut self, rng: &mut Rng, observation: &mut Observation) {
        self.env.reset(rng, observation);
        self.poses.extend(self.env.scene().map(Scene::pose));
    }
    fn step(&mut self, action: usize, rng: &mut Rng, observation: &mut Observation) -> Result<Step, EnvError> {
        let step = self.env.step(action, rng, observation)?;
        self.poses.extend(self.env.scene().map(Scene::pose));
        self.rewards.push(step.reward);
        Ok(step)
    }
}

/// Replays run `run` of agent `agent` (experiment seed `seed`) and records
/// its episode `episode` (counted from 0); `progress` counts the episodes.
pub fn replay(
    exp: &Experiment,
    agent: &str,
    run: usize,
    seed: u64,
    episode: usize,
    progress: &dyn crate::progress::Progress,
) -> Result<Trajectory, RenderError> {
    let names: Vec<&str> = exp.agents.iter().map(|a| a.name.as_str()).collect();
    let found = names.iter().position(|&n| n == agent);
    if let Some(a) = found.filter(|&a| exp.agents[a].options.continuous().is_some()) {
        return replay_continuous(exp, a, run, seed, episode, progress);
    }
    let mut env = exp.task.environment();
    let Some(layout) = env.scene().map(Scene::layout) else {
        return Err(RenderError::NoScene { experiment: exp.name.clone() });
    };
    let a = found.ok_or_else(|| RenderError::UnknownAgent { agent: agent.to_string(), known: names.join(", ") })?;
    crate::nn::flush_subnormals();
    let (mut learner, mut rng) = new_learner(exp, a, env.as_ref(), run_seed(seed, agent, run));
    let fail = |source| RenderError::Learn { agent: agent.to_string(), run, source };
    progress.set_length(episode as u64 + 1);
    for _ in 0..episode {
        learner.run_episode(env.as_mut(), &mut rng).map_err(fail)?;
        progress.inc(1);
    }
    learner.log_options(true);
    let mut recorder = Recorder { env: env.as_mut(), poses: vec![], rewards: vec![] };
    learner.run_episode(&mut recorder, &mut rng).map_err(fail)?;
    let (poses, rewards) = (recorder.poses, recorder.rewards);
    Ok(Trajectory {
        layout,
        poses,
        rewards,
        options: learner.take_option_log(),
        option_names: learner.options().options().iter().map(|o| o.name.clone()).collect(),
    })
}

/// Checks the header of run `run`'s weights file of `agent` in the results
/// directory `dir` against the agent the experiment builds
/// ([`super::results::read_weights`]): a replay of results that are not of
/// this experiment is refused. A run without a weights file (not finished)
/// passes: its replay is checked against nothing.
pub fn check_weights(dir: &Path, exp: &Experiment, agent: &str, run: usize) -> Result<(), RenderError> {
    let Some(a) = exp.agents.iter().position(|x| x.name == agent) else {
        let known = exp.agents.iter().map(|x| x.name.as_str()).collect::<Vec<_>>().join(", ");
        return Err(RenderError::UnknownAgent { agent: agent.to_string(), known });
    };
    let path = super::results::run_weights(dir, agent, run);
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(source) => return Err(RenderError::Read { path, source }),
    };
    let (learner, _) = super::runner::new_agent_learner(exp, a, run_seed(exp.seed, agent, run));
    let shape = learner.weights_shape(exp, a, run);
    super::results::read_weights(&text, &shape).map(|_| ()).map_err(|source| RenderError::Weights { path, source })
}

/// [`replay`] for an agent over continuous options: CACLA trained as
/// `ooi run` trains it ([`new_cacla`]), on the task's continuous
/// environment.
fn replay_continuous(
    exp: &Experiment,
    a: usize,
    run: usize,
    seed: u64,
    episode: usize,
    progress: &dyn crate::progress::Progress,
) -> Result<Trajectory, RenderError> {
    let agent = exp.agents[a].name.as_str();
    let no_scene = || RenderError::NoScene { experiment: exp.name.clone() };
    let mut env = exp.task.continuous_environment().ok_or_else(no_scene)?;
    let layout = env.scene().map(Scene::layout).ok_or_else(no_scene)?;
    crate::nn::flush_subnormals();
    let (mut cacla, mut rng) = new_cacla(exp, a, env.as_ref(), run_seed(seed, agent, run));
    let fail = |source| RenderError::Learn { agent: agent.to_string(), run, source };
    progress.set_length(episode as u64 + 1);
    for _ in 0..episode {
        cacla.run_episode(env.as_mut(), &mut rng).map_err(fail)?;
        progress.inc(1);
    }
    cacla.log_options(true);
    let mut recorder = ContinuousRecorder { env: env.as_mut(), poses: vec![], rewards: vec![] };
    cacla.run_episode(&mut recorder, &mut rng).map_err(fail)?;
    let (poses, rewards) = (recorder.poses, recorder.rewards);
    Ok(Trajectory {
        layout,
        poses,
        rewards,
        options: cacla.take_option_log(),
        option_names: cacla.options().options().iter().map(|o| o.name.clone()).collect(),
    })
}

/// [`Recorder`] over continuous actions.
struct ContinuousRecorder<'a> {
    env: &'a mut dyn ContinuousEnvironment,
    poses: Vec<Pose>,
    rewards: Vec<f32>,
}

impl ContinuousEnvironment for ContinuousRecorder<'_> {
    fn name(&self) -> &'static str {
        self.env.name()
    }
    fn n_features(&self) -> usize {
        self.env.n_features()
    }
    fn n_observations(&self) -> Option<usize> {
        self.env.n_observations()
    }
    fn action_bounds(&self) -> &crate::action::Bounds {
        self.env.action_bounds()
    }
    fn reset(&mut self, rng: &mut Rng, observation: &mut Observation) {
        self.env.reset(rng, observation);
        self.poses.extend(self.env.scene().map(Scene::pose));
    }
    fn step(&mut self, action: &[f32], rng: &mut Rng, observation: &mut Observation) -> Result<Step, ActionError> {
        let step = self.env.step(action, rng, observation)?;
        self.poses.extend(self.env.scene().map(Scene::pose));
        self.rewards.push(step.reward);
        Ok(step)
    }
}

/// Where `ooi render` reads its experiment from and writes its pictures.
pub struct Source {
    /// The experiment.
    pub experiment: Experiment,
    /// Its seed (the results' when rendering results).
    pub seed: u64,
    /// The results directory, if rendering results.
    pub results: Option<PathBuf>,
}

impl Source {
    /// A results directory written by `ooi run`, or an experiment.
    pub fn open(what: &str) -> Result<Source, RenderError> {
        let dir = Path::new(what);
        if dir.join("manifest.json").is_file() {
            let loaded = Loaded::read(dir)?;
            let path = dir.join("experiment.toml");
            let text =
                std::fs::read_to_string(&path).map_err(|source| RenderError::Read { path: path.clone(), source })?;
            let experiment = Experiment::parse(&text, &path.display().to_string())?;
            return Ok(Source { experiment, seed: loaded.manifest.seed, results: Some(dir.to_path_buf()) });
        }
        let experiment = Experiment::load(what)?;
        Ok(Source { seed: experiment.seed, experiment, results: None })
    }
}

fn rgb([r, g, b]: crate::scene::Colour) -> RGBColor {
    RGBColor(r, g, b)
}

/// Options coloured in groups: reds for the root's, greens and blues for the
/// terminals', greys for anything else.
fn option_colour(name: &str, index: usize) -> RGBColor {
    let shade = |base: [u8; 3], i: usize| {
        let k = [1.0, 0.75, 0.55, 0.4][i % 4];
        RGBColor((base[0] as f32 * k) as u8, (base[1] as f32 * k) as u8, (base[2] as f32 * k) as u8)
    };
    let mut chars = name.chars();
    let first = chars.next();
    let i = chars.as_str().parse::<usize>().map_or(index, |n| n.saturating_sub(1));
    match first {
        Some('R') => shade([230, 40, 40], i),
        Some('G') => shade([40, 190, 60], i),
        Some('B') => shade([50, 90, 230], i),
        _ => shade([160, 160, 160], index),
    }
}

/// The chart every step draws on: the arena, in its own coordinates.
type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf32, RangedCoordf32>>;

fn error<E: std::error::Error + Send + Sync>(x: DrawingAreaErrorKind<E>) -> RenderError {
    RenderError::Draw(format!("{x:?}"))
}

/// Draws the first `upto` steps of `t`, with the robot where they leave it.
fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    t: &Trajectory,
    upto: usize,
    title: &str,
) -> Result<(), RenderError>
where
    DB::ErrorType: 'static,
{
    let arena = t.layout.arena;
    root.fill(&WHITE).map_err(error)?;
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(34)
        .y_label_area_size(40)
        .build_cartesian_2d(-0.05f32..arena.0 + 0.05, -0.05f32..arena.1 + 0.05)
        .map_err(error)?;
    chart
        .configure_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .label_style(("sans-serif", 12))
        .light_line_style(RGBColor(240, 240, 240))
        .draw()
        .map_err(error)?;
    draw_fixtures(&mut chart, &t.layout)?;
    draw_path(&mut chart, t, upto)?;
    draw_rewards(&mut chart, t, upto)?;
    draw_robot(&mut chart, t, upto)?;
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerMiddle)
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(180, 180, 180))
        .label_font(("sans-serif", 12))
        .draw()
        .map_err(error)?;
    root.present().map_err(error)?;
    Ok(())
}

/// What does not move: the walls, then the markers over them.
fn draw_fixtures<'a, DB: DrawingBackend + 'a>(chart: &mut Chart<'a, DB>, layout: &Layout) -> Result<(), RenderError>
where
    DB::ErrorType: 'static,
{
    for &(a, b) in &layout.walls {
        chart.draw_series(std::iter::once(PathElement::new(vec![a, b], BLACK.stroke_width(4)))).map_err(error)?;
    }
    for m in &layout.markers {
        let (p, q) = m.segment;
        chart
            .draw_series(std::iter::once(PathElement::new(vec![p, q], rgb(m.colour).stroke_width(10))))
            .map_err(error)?;
    }
    Ok(())
}

/// The path of the first `upto` steps, one polyline per stretch of one
/// option, in the option's colour (each option in the legend once).
fn draw_path<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    t: &Trajectory,
    upto: usize,
) -> Result<(), RenderError>
where
    DB::ErrorType: 'static,
{
    let mut start = 0;
    let mut labelled = vec![false; t.option_names.len()];
    while start < upto {
        let o = t.options[start];
        let mut end = start;
        while end < upto && t.options[end] == o {
            end += 1;
        }
        let name = &t.option_names[o];
        let colour = option_colour(name, o);
        let points: Vec<(f32, f32)> = t.poses[start..=end].iter().map(|p| (p.x, p.y)).collect();
        let series =
            chart.draw_series(std::iter::once(PathElement::new(points, colour.stroke_width(2)))).map_err(error)?;
        if !labelled[o] {
            labelled[o] = true;
            series
                .label(name.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], colour.stroke_width(3)));
        }
        start = end;
    }
    Ok(())
}

/// A circle where each reward the scene marks was received.
fn draw_rewards<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    t: &Trajectory,
    upto: usize,
) -> Result<(), RenderError>
where
    DB::ErrorType: 'static,
{
    for mark in &t.layout.rewards {
        let colour = rgb(mark.colour);
        let points: Vec<(f32, f32)> = t.rewards[..upto]
            .iter()
            .enumerate()
            .filter(|(_, &r)| mark.when.holds(r))
            .map(|(i, _)| (t.poses[i + 1].x, t.poses[i + 1].y))
            .collect();
        if !points.is_empty() {
            chart
                .draw_series(points.into_iter().map(|p| Circle::new(p, 6, colour.stroke_width(2))))
                .map_err(error)?
                .label(mark.label.as_str())
                .legend(move |(x, y)| Circle::new((x + 8, y), 5, colour.stroke_width(2)));
        }
    }
    Ok(())
}

/// The start as a dot, and the robot after `upto` steps: its disc to scale
/// and its heading.
fn draw_robot<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    t: &Trajectory,
    upto: usize,
) -> Result<(), RenderError>
where
    DB::ErrorType: 'static,
{
    let start_pose = t.poses[0];
    chart.draw_series(std::iter::once(Circle::new((start_pose.x, start_pose.y), 4, BLACK.filled()))).map_err(error)?;
    let p = t.poses[upto];
    let radius = t.layout.agent_radius;
    let disc: Vec<(f32, f32)> = (0..=24)
        .map(|i| {
            let a = i as f32 * std::f32::consts::TAU / 24.0;
            (p.x + radius * a.cos(), p.y + radius * a.sin())
        })
        .collect();
    let nose = (p.x + 1.8 * radius * p.heading.cos(), p.y + 1.8 * radius * p.heading.sin());
    chart.draw_series(std::iter::once(Polygon::new(disc, RGBColor(60, 60, 60).mix(0.8)))).map_err(error)?;
    chart
        .draw_series(std::iter::once(PathElement::new(vec![(p.x, p.y), nose], BLACK.stroke_width(2))))
        .map_err(error)?;
    Ok(())
}

/// Writes `<prefix>.svg` and `<prefix>.png`, never over an existing file.
pub fn write(t: &Trajectory, title: &str, prefix: &Path) -> Result<[PathBuf; 2], RenderError> {
    register_font();
    let svg_path = prefix.with_extension("svg");
    let png_path = prefix.with_extension("png");
    for p in [&svg_path, &png_path] {
        if p.exists() {
            return Err(RenderError::Exists(p.clone()));
        }
    }
    let size = (900, 720);
    let mut svg = String::new();
    let all = t.options.len();
    draw(&SVGBackend::with_string(&mut svg, size).into_drawing_area(), t, all, title)?;
    write_atomic(&svg_path, svg.as_bytes())?;
    let tmp = prefix.with_extension("tmp.png");
    draw(&BitMapBackend::new(&tmp, size).into_drawing_area(), t, all, title)?;
    std::fs::rename(&tmp, &png_path).map_err(|source| RenderError::Rename { path: png_path.clone(), source })?;
    Ok([svg_path, png_path])
}

/// Writes `<prefix>.gif`: the episode as an animation of at most 100 frames
/// at 25 frames a second, never over an existing file.
pub fn write_gif(t: &Trajectory, title: &str, prefix: &Path) -> Result<PathBuf, RenderError> {
    register_font();
    let path = prefix.with_extension("gif");
    if path.exists() {
        return Err(RenderError::Exists(path));
    }
    let tmp = prefix.with_extension("tmp.gif");
    let all = t.options.len();
    let every = all.div_ceil(100).max(1);
    {
        let root = BitMapBackend::gif(&tmp, (480, 384), 40)
            .map_err(|e| RenderError::Gif { path: tmp.clone(), detail: format!("{e:?}") })?
            .into_drawing_area();
        let mut upto = 0;
        loop {
            draw(&root, t, upto, &format!("{title} — step {upto}"))?;
            if upto == all {
                break;
            }
            upto = (upto + every).min(all);
        }
    }
    std::fs::rename(&tmp, &path).map_err(|source| RenderError::Rename { path: path.clone(), source })?;
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn option_colours_follow_the_names() {
        assert_eq!(option_colour("R1", 0), RGBColor(230, 40, 40));
        assert_eq!(option_colour("G2", 5).1, (190.0 * 0.75) as u8);
        // Any other name, even a non-ASCII one, gets a grey by its index.
        assert_eq!(option_colour("ω3", 2), option_colour("forward", 2));
    }

    fn hidden() -> crate::progress::NoProgress {
        crate::progress::NoProgress
    }

    /// The expert's replayed episode is a real one: rewards from arrivals,
    /// options in the order the expert picks them, a path that stays in the
    /// arena; and the replay is the same twice.
    #[test]
    fn an_expert_episode_replays_identically() {
        let exp = Experiment::load("khepera").unwrap();
        let t = replay(&exp, "expert", 0, 1, 2, &hidden()).unwrap();
        assert_eq!(t.poses.len(), t.options.len() + 1);
        assert_eq!(t.rewards.len(), t.options.len());
        assert_eq!(t.option_names[t.options[0]], "G1", "the expert starts with G1");
        let ret: f32 = t.rewards.iter().sum();
        let arrivals = t.rewards.iter().filter(|r| r.abs() > 1.0).count();
        assert!(arrivals >= 3 && ret > 0.0, "{arrivals} arrivals, return {ret}");
        let (w, h) = t.layout.arena;
        assert!(t.poses.iter().all(|p| p.x > 0.0 && p.x < w && p.y > 0.0 && p.y < h));
        let again = replay(&exp, "expert", 0, 1, 2, &hidden()).unwrap();
        assert_eq!(again.poses, t.poses);
        let e = replay(&exp, "nobody", 0, 1, 0, &hidden()).unwrap_err();
        assert!(matches!(e, RenderError::UnknownAgent { .. }), "{e}");
        assert!(e.to_string().starts_with("unknown agent `nobody`; the experiment has: ooi, "), "{e}");
        let e = replay(&Experiment::load("treemaze").unwrap(), "ooi-14", 0, 1, 0, &hidden()).unwrap_err();
        assert_eq!(e.to_string(), "`treemaze` is not a khepera experiment: only the robot's arena can be rendered");
    }

    /// A continuous agent's episode replays as `ooi run` trains it: the
    /// wheel-speed robot's poses, one option per step, the same return as
    /// the run's record of that episode; Dial, continuous but no arena, is
    /// refused.
    #[test]
    fn a_continuous_episode_replays_as_trained() {
        let exp = Experiment::load("khepera-continuous").unwrap();
        let t = replay(&exp, "ooi", 0, 1, 1, &hidden()).unwrap();
        assert_eq!((t.poses.len(), t.rewards.len()), (t.options.len() + 1, t.options.len()));
        assert_eq!(t.option_names.len(), 12);
        let ret: f32 = t.rewards.iter().sum();
        let (record, _, _) =
            crate::experiment::train_run(&exp, 0, 2, run_seed(1, "ooi", 0), &hidden()).expect("trains");
        assert_eq!((ret, t.rewards.len() as u32), (record.returns[1], record.lengths[1]));
        let moved = t.poses.windows(2).filter(|p| p[0] != p[1]).count();
        assert!(moved > t.poses.len() / 2, "the robot drives: {moved} of {} steps", t.poses.len());
        let e = replay(&Experiment::load("dial").unwrap(), "ooi", 0, 1, 0, &hidden()).unwrap_err();
        assert_eq!(e.to_string(), "`dial` is not a khepera experiment: only the robot's arena can be rendered");
    }
}
