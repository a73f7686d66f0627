//! Sun and Moon ephemerides.
