//! Reports people read: one document model rendered as Markdown and as a
//! single-file HTML page ([`document`]), the SVG plots they embed ([`plot`]), and
//! each pipeline's own products rendered from the data it returns: [`propagate`]
//! (`apsis propagate`), [`target`] (`apsis target`), [`campaign`] (`apsis evaluate`),
//! [`eol`] (`apsis eol` and the end-of-life section of every campaign report),
//! [`optimize`] (`apsis optimize`, its trades and the robust verification) and
//! [`montecarlo`] (`apsis montecarlo`, the paper's single-burn study, with its plots in
//! [`montecarlo_plot`]) and [`montecarlo_campaign`] (`apsis montecarlo --campaign`).
//!
//! This is the top library floor (`crate::layers`): a pipeline returns data and never
//! calls in here; the runners in `commands` hand that data to these renderers.

pub mod campaign;
pub mod document;
pub mod eol;
pub mod montecarlo;
pub mod montecarlo_campaign;
pub mod montecarlo_plot;
pub mod optimize;
pub mod plot;
pub mod propagate;
pub mod target;
