//! Reports people read: one document model rendered as Markdown and as a
//! single-file HTML page ([`document`]), and the SVG plots they embed ([`plot`]).

pub mod document;
pub mod plot;
