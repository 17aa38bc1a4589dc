//! What a picture of an environment shows, as plain shapes: an environment
//! that can be drawn from above describes itself through [`Scene`], and the
//! picture (`ooi render`, [`crate::experiment::render`]) draws what it is
//! told, knowing no environment's internals.
//!
//! Coordinates are the environment's own (metres for Khepera), x rightwards
//! and y upwards; the picture shows the rectangle from the origin to
//! [`Layout::arena`].

/// An environment seen from above: what does not move ([`Scene::layout`])
/// and where the agent is now ([`Scene::pose`]). An [`crate::Environment`]
/// that implements it says so in [`crate::Environment::scene`].
pub trait Scene {
    /// The arena, its walls and markers, and the agent's size.
    fn layout(&self) -> Layout;
    /// The agent's pose now (after the last `reset` or `step`).
    fn pose(&self) -> Pose;
}

/// An agent's position and heading.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// x.
    pub x: f32,
    /// y.
    pub y: f32,
    /// Heading (rad, 0 along +x, counter-clockwise).
    pub heading: f32,
}

/// An RGB colour.
pub type Colour = [u8; 3];

/// A straight segment from one point to another.
pub type Segment = ((f32, f32), (f32, f32));

/// A coloured panel, drawn as a thick segment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Marker {
    /// Where the panel lies.
    pub segment: Segment,
    /// Its colour.
    pub colour: Colour,
}

/// A reward worth marking where it was received, with its legend.
#[derive(Clone, Debug, PartialEq)]
pub struct RewardMark {
    /// The rewards marked.
    pub when: Beyond,
    /// The mark's colour.
    pub colour: Colour,
    /// The legend's text.
    pub label: String,
}

/// Which rewards a [`RewardMark`] marks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Beyond {
    /// Rewards greater than this.
    Above(f32),
    /// Rewards less than this.
    Below(f32),
}

impl Beyond {
    /// Whether `reward` is marked.
    pub fn holds(self, reward: f32) -> bool {
        match self {
            Beyond::Above(x) => reward > x,
            Beyond::Below(x) => reward < x,
        }
    }
}

/// What does not move in a [`Scene`].
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    /// Width and height of the arena, from the origin.
    pub arena: (f32, f32),
    /// Walls, in drawing order.
    pub walls: Vec<Segment>,
    /// Markers, drawn over the walls.
    pub markers: Vec<Marker>,
    /// The agent's radius, to draw it to scale.
    pub agent_radius: f32,
    /// Rewards marked where they were received.
    pub rewards: Vec<RewardMark>,
}
