//! Reports people read: one document model rendered as Markdown and as a
//! single-file HTML page ([`document`]), the SVG plots they embed ([`plot`]), and
//! each pipeline's own products rendered from the data it returns ([`campaign`]
//! for `apsis evaluate`, [`target`] for `apsis target`).

pub mod campaign;
pub mod document;
pub mod montecarlo;
pub mod montecarlo_campaign;
pub mod montecarlo_plot;
pub mod plot;
pub mod target;
