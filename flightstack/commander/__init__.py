"""Flight modes, arming, failsafes and missions: state machines that turn requests and the
vehicle state into set-points for the FlightController. No clock or socket: time comes in as t_us."""
