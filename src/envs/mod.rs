//! The paper's environments, one file each.

pub mod treemaze;

pub use treemaze::{TreeMaze, TreeMazeConfig};
