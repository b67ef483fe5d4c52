//! Rendering first-return representations into grids (thesis eqs. 3.29–3.36).

mod polar;

pub use polar::render_hard;
