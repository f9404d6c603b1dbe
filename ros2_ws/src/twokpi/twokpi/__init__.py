"""twokpi: the 2kπ juggling robot stack (pure logic in `core`, ROS shell in `nodes`)."""
