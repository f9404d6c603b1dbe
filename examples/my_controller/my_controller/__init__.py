"""An example control law for twokpi, registered as the pendulum law "quick"."""
