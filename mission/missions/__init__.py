"""QGC WPL 110 mission files shipped with flightstack (a package so that installs carry them)."""
