"""What the firmware knows of itself: depth and climb rate from pressure and the accelerometer, the battery, the rangefinder, surface and bottom contact."""
