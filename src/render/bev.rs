//! Cartesian bird's-eye-view (BEV) rendering of polar grids.
//!
//! A [`BevSpec`] fixes a rectangle in the **radar frame** (x forward, y left, metres) and a
//! square cell size. Each Cartesian cell takes the state of the polar cell its centre falls
//! in, found with the geometry's O(1) nearest-bin look-ups; cells whose centre lies outside the
//! polar field of view (outside the azimuth limits or the range span) are unknown.
//!
//! **Ground-plane assumption.** The polar grid's range is the radar's *slant* range
//! √(x² + y² + z²). A BEV cell at (x, y) is looked up at the *horizontal* range √(x² + y²),
//! i.e. every return is taken to lie in the radar's horizontal plane (z = 0 in the radar
//! frame). A return at height h relative to the radar is therefore drawn too far out by
//! r − √(r² − h²) ≈ h²/(2r): 0.05 m for h = 1 m at r = 10 m, below one RaDelft range bin
//! (0.100 m) beyond about 5 m.
//!
//! Layout follows ROS `nav_msgs/OccupancyGrid`: arrays are (height, width) = (ny, nx), row
//! `iy` = 0 at `y_min`, column `ix` = 0 at `x_min`, x fastest. Cell (ix, iy) has its centre at
//! (x_min + (ix + ½)·res, y_min + (iy + ½)·res).
#![allow(
    clippy::indexing_slicing,
    reason = "the look-up table is built for the output raster it indexes (shape bounded by MAX_BEV_CELLS); polar indices come from it"
)]

use ndarray::Array2;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::first_return::FirstReturn;
use crate::geometry::PolarGeometry;
use crate::grid::{CellState, SoftGrid, ThreeStateGrid};
use crate::grid_renderer::GridRenderer;
use crate::render::polar::hard_state;

/// Largest BEV grid a spec may ask for (cells); a guard against a typo allocating gigabytes.
pub const MAX_BEV_CELLS: usize = 1 << 26;

/// Extent and resolution of a BEV grid in the radar frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BevSpec {
    /// Rear edge, m (radar frame x).
    pub x_min: f64,
    /// Front edge, m. The grid covers [x_min, x_min + nx·res) with nx = ⌈(x_max − x_min)/res⌉.
    pub x_max: f64,
    /// Right edge, m (radar frame y; y is positive to the left).
    pub y_min: f64,
    /// Left edge, m. The grid covers [y_min, y_min + ny·res), ny = ⌈(y_max − y_min)/res⌉.
    pub y_max: f64,
    /// Cell edge length, m.
    pub resolution_m: f64,
}

impl BevSpec {
    /// A spec covering the whole field of view of a geometry (x from 0 to the maximum range,
    /// y ± the maximum range) at `resolution_m`.
    pub fn covering(geometry: &PolarGeometry, resolution_m: f64) -> Self {
        let r_max = geometry.range_of(geometry.range_bins().saturating_sub(1)) + 0.5 * geometry.range_bin_m();
        BevSpec { x_min: 0.0, x_max: r_max, y_min: -r_max, y_max: r_max, resolution_m }
    }

    /// Check the spec: finite bounds, min < max, resolution > 0, at most [`MAX_BEV_CELLS`].
    pub fn validate(&self) -> Result<()> {
        for (field, v) in [
            ("bev.x_min", self.x_min),
            ("bev.x_max", self.x_max),
            ("bev.y_min", self.y_min),
            ("bev.y_max", self.y_max),
            ("bev.resolution_m", self.resolution_m),
        ] {
            crate::check::finite(field, v)?;
        }
        crate::check::positive("bev.resolution_m", self.resolution_m)?;
        if self.x_max <= self.x_min {
            return Err(Error::params("bev.x_max", format!("must exceed x_min = {}, got {}", self.x_min, self.x_max)));
        }
        if self.y_max <= self.y_min {
            return Err(Error::params("bev.y_max", format!("must exceed y_min = {}, got {}", self.y_min, self.y_max)));
        }
        let (nx, ny) = (self.cells_along(self.x_max - self.x_min), self.cells_along(self.y_max - self.y_min));
        if nx.saturating_mul(ny) > MAX_BEV_CELLS {
            return Err(Error::params(
                "bev",
                format!("{nx} × {ny} cells exceed the limit of {MAX_BEV_CELLS}; use a coarser resolution"),
            ));
        }
        Ok(())
    }

    fn cells_along(&self, extent: f64) -> usize {
        // A relative slack so that 10 m / 0.1 m gives 100 cells, not 101 from rounding.
        let n = extent / self.resolution_m;
        ((n - 1e-9 * n.max(1.0)).ceil().max(1.0)).min(usize::MAX as f64) as usize
    }

    /// Number of columns nx (along x).
    pub fn width(&self) -> usize {
        self.cells_along(self.x_max - self.x_min)
    }
    /// Number of rows ny (along y).
    pub fn height(&self) -> usize {
        self.cells_along(self.y_max - self.y_min)
    }
    /// Centre of cell (ix, iy) in the radar frame, m.
    pub fn cell_centre(&self, ix: usize, iy: usize) -> (f64, f64) {
        (self.x_min + (ix as f64 + 0.5) * self.resolution_m, self.y_min + (iy as f64 + 0.5) * self.resolution_m)
    }
    /// The cell containing a point (x, y) of the radar frame, or `None` outside the grid.
    pub fn cell_of(&self, x: f64, y: f64) -> Option<(usize, usize)> {
        let fx = (x - self.x_min) / self.resolution_m;
        let fy = (y - self.y_min) / self.resolution_m;
        if !(fx >= 0.0 && fy >= 0.0) {
            return None;
        }
        let (ix, iy) = (fx.floor() as usize, fy.floor() as usize);
        (ix < self.width() && iy < self.height()).then_some((ix, iy))
    }
}

/// A hard BEV grid: (height, width) = (ny, nx) cells, row 0 at `y_min`, x fastest.
#[derive(Clone, Debug, PartialEq)]
pub struct BevGrid {
    /// Extent and resolution.
    pub spec: BevSpec,
    /// Cell states, (ny, nx); `cells[[iy, ix]]`.
    pub cells: Array2<CellState>,
}

impl BevGrid {
    /// State of cell (ix, iy); `None` outside.
    pub fn get(&self, ix: usize, iy: usize) -> Option<CellState> {
        self.cells.get((iy, ix)).copied()
    }
    /// State of the cell containing radar-frame point (x, y), m; `None` outside the grid.
    pub fn at_point(&self, x: f64, y: f64) -> Option<CellState> {
        let (ix, iy) = self.spec.cell_of(x, y)?;
        self.get(ix, iy)
    }
}

/// A soft BEV grid: per-cell P(free), P(occupied), P(unknown), each (ny, nx), summing to 1;
/// cells outside the field of view have P(unknown) = 1.
#[derive(Clone, Debug, PartialEq)]
pub struct BevSoftGrid {
    /// Extent and resolution.
    pub spec: BevSpec,
    /// P(free), (ny, nx).
    pub free: Array2<f32>,
    /// P(occupied), (ny, nx).
    pub occupied: Array2<f32>,
    /// P(unknown), (ny, nx).
    pub unknown: Array2<f32>,
}

/// Marks a BEV cell outside the polar field of view in the look-up table.
const OUTSIDE: u32 = u32::MAX;

/// Renders polar grids into a Cartesian BEV grid. The cell → polar-cell look-up table is built
/// once in [`BevRenderer::new`]; rendering is a gather and does not allocate.
#[derive(Clone, Debug)]
pub struct BevRenderer {
    geometry: PolarGeometry,
    spec: BevSpec,
    /// Per BEV cell (row-major, x fastest): flat polar index `range_bin · A + azimuth_bin`, or
    /// [`OUTSIDE`].
    lookup: Vec<u32>,
}

impl BevRenderer {
    /// Build the look-up table for a geometry and a spec. Errors on an invalid spec or a polar
    /// grid too large to index with 32 bits.
    pub fn new(geometry: &PolarGeometry, spec: BevSpec) -> Result<Self> {
        spec.validate()?;
        let (range_bins, azimuth_bins) = geometry.grid_shape();
        if range_bins.saturating_mul(azimuth_bins) >= OUTSIDE as usize {
            return Err(Error::params("geometry", "polar grid too large for a BEV look-up table"));
        }
        let (nx, ny) = (spec.width(), spec.height());
        let mut lookup = Vec::with_capacity(nx * ny);
        for iy in 0..ny {
            for ix in 0..nx {
                let (x, y) = spec.cell_centre(ix, iy);
                // Ground-plane assumption: horizontal range stands in for slant range.
                let range = x.hypot(y);
                let polar = geometry
                    .nearest_range_bin(range)
                    .zip(geometry.nearest_azimuth_bin(y.atan2(x)))
                    .map(|(r, a)| (r * azimuth_bins + a) as u32);
                lookup.push(polar.unwrap_or(OUTSIDE));
            }
        }
        Ok(BevRenderer { geometry: geometry.clone(), spec, lookup })
    }

    /// The spec.
    pub fn spec(&self) -> &BevSpec {
        &self.spec
    }
    /// The geometry.
    pub fn geometry(&self) -> &PolarGeometry {
        &self.geometry
    }
    /// The polar cell (range bin, azimuth bin) that BEV cell (ix, iy) shows, or `None` when the
    /// cell is outside the field of view or the grid.
    pub fn polar_cell(&self, ix: usize, iy: usize) -> Option<(usize, usize)> {
        if ix >= self.spec.width() {
            return None;
        }
        let idx = *self.lookup.get(iy * self.spec.width() + ix)?;
        let a = self.geometry.azimuth_bins();
        (idx != OUTSIDE).then(|| (idx as usize / a, idx as usize % a))
    }

    /// Write `value(polar cell)` (row-major, x fastest) into `out`, one entry per BEV cell;
    /// `None` = outside the field of view.
    pub(crate) fn gather<T>(&self, out: &mut [T], mut value: impl FnMut(Option<(usize, usize)>) -> T) {
        let a = self.geometry.azimuth_bins();
        for (o, &idx) in out.iter_mut().zip(&self.lookup) {
            *o = value((idx != OUTSIDE).then(|| (idx as usize / a, idx as usize % a)));
        }
    }

    pub(crate) fn check_polar(&self, what: &str, dim: (usize, usize)) -> Result<()> {
        let expected = self.geometry.grid_shape();
        if dim != expected {
            return Err(Error::shape(
                format!("{what} for BEV rendering on geometry `{}`", self.geometry.name()),
                format!("{expected:?} (R, A)"),
                format!("{dim:?}"),
            ));
        }
        Ok(())
    }

    fn check_out(&self, what: &str, dim: (usize, usize)) -> Result<()> {
        let expected = (self.spec.height(), self.spec.width());
        if dim != expected {
            return Err(Error::shape(
                format!("BEV output {what}"),
                format!("{expected:?} (ny, nx)"),
                format!("{dim:?}"),
            ));
        }
        Ok(())
    }

    fn hard_into(&self, out: &mut BevGrid, state: impl Fn(usize, usize) -> CellState) -> Result<()> {
        self.check_out("grid", out.cells.dim())?;
        out.spec = self.spec;
        let cells =
            out.cells.as_slice_mut().ok_or_else(|| Error::shape("BEV output grid", "standard layout", "strided"))?;
        self.gather(cells, |p| p.map_or(CellState::Unknown, |(r, a)| state(r, a)));
        Ok(())
    }
}

impl GridRenderer<FirstReturn> for BevRenderer {
    type Output = BevGrid;
    fn name(&self) -> &str {
        "bev"
    }
    fn allocate(&self) -> BevGrid {
        BevGrid {
            spec: self.spec,
            cells: Array2::from_elem((self.spec.height(), self.spec.width()), CellState::Unknown),
        }
    }
    /// Each cell takes the hard-rendered state of its polar cell (free before the first
    /// return, occupied at it, unknown after; no-hit columns free).
    fn render_into(&self, input: &FirstReturn, out: &mut BevGrid) -> Result<()> {
        self.check_polar("first return", (input.range_bins(), input.azimuth_bins()))?;
        let bins = input.bins();
        self.hard_into(out, |r, a| hard_state(r, bins[a]))
    }
}

impl GridRenderer<ThreeStateGrid> for BevRenderer {
    type Output = BevGrid;
    fn name(&self) -> &str {
        "bev"
    }
    fn allocate(&self) -> BevGrid {
        <Self as GridRenderer<FirstReturn>>::allocate(self)
    }
    fn render_into(&self, input: &ThreeStateGrid, out: &mut BevGrid) -> Result<()> {
        self.check_polar("three-state grid", input.dim())?;
        self.hard_into(out, |r, a| input.cells[[r, a]])
    }
}

impl GridRenderer<SoftGrid> for BevRenderer {
    type Output = BevSoftGrid;
    fn name(&self) -> &str {
        "bev-soft"
    }
    fn allocate(&self) -> BevSoftGrid {
        let z = Array2::zeros((self.spec.height(), self.spec.width()));
        BevSoftGrid { spec: self.spec, free: z.clone(), occupied: z.clone(), unknown: z }
    }
    fn render_into(&self, input: &SoftGrid, out: &mut BevSoftGrid) -> Result<()> {
        for (name, dim) in [
            ("soft grid `free`", input.free.dim()),
            ("soft grid `occupied`", input.occupied.dim()),
            ("soft grid `unknown`", input.unknown.dim()),
        ] {
            self.check_polar(name, dim)?;
        }
        for (name, dim) in [("free", out.free.dim()), ("occupied", out.occupied.dim()), ("unknown", out.unknown.dim())]
        {
            self.check_out(name, dim)?;
        }
        out.spec = self.spec;
        let strided = || Error::shape("BEV soft output", "standard layout", "strided");
        let free = out.free.as_slice_mut().ok_or_else(strided)?;
        self.gather(free, |p| p.map_or(0.0, |(r, a)| input.free[[r, a]]));
        let occupied = out.occupied.as_slice_mut().ok_or_else(strided)?;
        self.gather(occupied, |p| p.map_or(0.0, |(r, a)| input.occupied[[r, a]]));
        let unknown = out.unknown.as_slice_mut().ok_or_else(strided)?;
        self.gather(unknown, |p| p.map_or(1.0, |(r, a)| input.unknown[[r, a]]));
        Ok(())
    }
}
