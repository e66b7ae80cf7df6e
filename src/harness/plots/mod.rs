//! The report's figures: the chart engine ([`chart`]), its SVG post-processing (`svg`: drawn
//! large, written back at logical size with sub-pixel coordinates and dash patterns) and the
//! panels drawn from the runs ([`panels`]: each scenario's declared panels, and the
//! conservation plots per method).

pub mod chart;
pub mod panels;
mod svg;

pub use chart::{
    decimate, palette, render, variant_color, Chart, PlotSink, Series, Written, MAX_POINTS,
};
