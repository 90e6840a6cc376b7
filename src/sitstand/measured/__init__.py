"""Measured motion: full-body OpenSim coordinates mapped to the study's three links,
segmentation of sit–stand–sit trials, inverse dynamics of measured rises, and the
curve-comparison metrics used to check predictions against measurements."""
