"""The SITL process: the vehicle's wiring, its fixed-rate loop and compiled spans, pacing, and the files it keeps."""
