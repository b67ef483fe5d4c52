//! Rendering first-return representations into grids (thesis eqs. 3.29–3.36).
//!
//! * [`polar`]: the radar's own (R, A) grid — hard ([`render_hard`]) and soft
//!   ([`render_soft`]), each with a variant writing into a caller-owned buffer.
//! * [`bev`]: a Cartesian bird's-eye view in the radar frame ([`BevRenderer`]).
//! * [`ros`]: the ROS `nav_msgs/OccupancyGrid` convention ([`RosExporter`]).
//!
//! All of them implement [`GridRenderer`](crate::renderer::GridRenderer).

pub mod bev;
pub mod polar;
pub mod ros;

pub use bev::{BevGrid, BevRenderer, BevSoftGrid, BevSpec};
pub use polar::{hard_state, render_hard, render_hard_into, render_soft, render_soft_into, PolarRenderer};
pub use ros::{ros_value, RosExporter, RosOccupancyGrid, RosPose2D, ROS_FREE, ROS_OCCUPIED, ROS_UNKNOWN};
