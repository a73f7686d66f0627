//! The propagator: force models + integrator + events.
