//! The report's figures: the chart engine ([`chart`]) and the panels drawn from the runs
//! ([`panels`]: each scenario's declared panels, and the conservation plots per method).

pub mod chart;
pub mod panels;

pub use chart::{
    decimate, palette, render, variant_color, Chart, PlotSink, Series, Written, MAX_POINTS,
};
