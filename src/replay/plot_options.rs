//! What the figure looks like: kept apart from the drawing so builds without the `plot`
//! feature (the daemon build) still take `--plot` and refuse it with the reason.

/// Size and labelling of the figure.
#[derive(Debug, Clone, PartialEq)]
pub struct PlotOptions {
    /// Title line above the panels.
    pub title: String,
    /// Vehicle time shown as 0 on the time axis, seconds (the log start, or a sim's boot
    /// offset so that the axis is flight time).
    pub origin_s: f64,
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
}

impl Default for PlotOptions {
    fn default() -> Self {
        PlotOptions {
            title: String::new(),
            origin_s: 0.0,
            width: 1400,
            height: 1200,
        }
    }
}
