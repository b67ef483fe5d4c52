//! [`GridRenderer`]: the renderer **trait** — a first-return representation → a grid in some
//! output space. The implementations, and the rendering functions they call, live in
//! [`render`](crate::render) (`src/render/`).
//!
//! Shipped renderers:
//!
//! | renderer | input | output |
//! |---|---|---|
//! | [`PolarRenderer`](crate::render::PolarRenderer) | [`FirstReturn`](crate::FirstReturn) | [`ThreeStateGrid`](crate::ThreeStateGrid) (hard, eqs. 3.35–3.36) |
//! | [`PolarRenderer`](crate::render::PolarRenderer) | [`FirstReturnDistribution`](crate::FirstReturnDistribution) | [`SoftGrid`](crate::SoftGrid) (soft, eqs. 3.29–3.34) |
//! | [`BevRenderer`](crate::render::BevRenderer) | `FirstReturn`, `ThreeStateGrid` | [`BevGrid`](crate::render::BevGrid) (Cartesian, radar frame) |
//! | [`BevRenderer`](crate::render::BevRenderer) | `FirstReturnDistribution`, `SoftGrid` | [`BevSoftGrid`](crate::render::BevSoftGrid) |
//! | [`RosExporter`](crate::render::RosExporter) | `FirstReturn`, `ThreeStateGrid` | [`RosOccupancyGrid`](crate::render::RosOccupancyGrid) (`nav_msgs/OccupancyGrid`) |
//!
//! The trait is generic over its input so that one renderer can accept several
//! representations, and has one associated output type per input. It is object safe:
//! `Box<dyn GridRenderer<FirstReturn, Output = ThreeStateGrid>>` works.

use crate::error::Result;

/// Renders a first-return representation `I` into a grid of type [`Output`](Self::Output).
///
/// Plans (look-up tables, shapes) are built when the renderer is constructed; the per-frame
/// [`render_into`](Self::render_into) writes into a caller-owned buffer (from
/// [`allocate`](Self::allocate)) and does not allocate.
pub trait GridRenderer<I: ?Sized> {
    /// The grid this renderer produces.
    type Output;
    /// Short name of the output space (e.g. `"polar-hard"`, `"bev"`).
    fn name(&self) -> &str;
    /// A buffer of the right shape for [`render_into`](Self::render_into) (contents unspecified).
    fn allocate(&self) -> Self::Output;
    /// Render `input` into `out`. Errors (never panics) if `input` does not match the
    /// renderer's geometry or `out` has the wrong shape.
    fn render_into(&self, input: &I, out: &mut Self::Output) -> Result<()>;
    /// Render into a freshly allocated grid.
    fn render(&self, input: &I) -> Result<Self::Output> {
        let mut out = self.allocate();
        self.render_into(input, &mut out)?;
        Ok(out)
    }
}

impl<I: ?Sized, T: GridRenderer<I> + ?Sized> GridRenderer<I> for &T {
    type Output = T::Output;
    fn name(&self) -> &str {
        (**self).name()
    }
    fn allocate(&self) -> T::Output {
        (**self).allocate()
    }
    fn render_into(&self, input: &I, out: &mut T::Output) -> Result<()> {
        (**self).render_into(input, out)
    }
}

impl<I: ?Sized, T: GridRenderer<I> + ?Sized> GridRenderer<I> for Box<T> {
    type Output = T::Output;
    fn name(&self) -> &str {
        (**self).name()
    }
    fn allocate(&self) -> T::Output {
        (**self).allocate()
    }
    fn render_into(&self, input: &I, out: &mut T::Output) -> Result<()> {
        (**self).render_into(input, out)
    }
}
