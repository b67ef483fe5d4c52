//! The renderers: implementations of the [`GridRenderer`](crate::grid_renderer::GridRenderer)
//! trait (which lives in `grid_renderer.rs`) and the rendering functions behind them
//! (thesis eqs. 3.29–3.36). This is the one place where a first return becomes a grid; estimators
//! call it rather than rendering on their own.
//!
//! * [`polar`]: the radar's own (R, A) grid — hard ([`render_hard`], [`render_hard_with`] with
//!   the [`NoHit`] choice: no-hit columns all free or all unknown) and soft ([`render_soft`]),
//!   each with a variant writing into a caller-owned buffer.
//! * [`bev`]: a Cartesian bird's-eye view in the radar frame ([`BevRenderer`]).
//! * [`ros`]: the ROS `nav_msgs/OccupancyGrid` convention ([`RosExporter`]).

pub mod bev;
pub mod polar;
pub mod ros;

pub use bev::{BevGrid, BevRenderer, BevSoftGrid, BevSpec};
pub use polar::{
    hard_state, render_hard, render_hard_into, render_hard_into_with, render_hard_with, render_soft, render_soft_into,
    NoHit, PolarRenderer,
};
pub use ros::{ros_value, RosExporter, RosOccupancyGrid, RosPose2D, ROS_FREE, ROS_OCCUPIED, ROS_UNKNOWN};
