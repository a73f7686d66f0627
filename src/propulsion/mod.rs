//! Propulsion: blow-down tank, chemical thrusters, finite burns.
