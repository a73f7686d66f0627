//! Orbital elements: Keplerian (osculating) and mean.
