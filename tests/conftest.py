"""Tests run on Warp's CPU device, whatever the machine has."""

import warp as wp

wp.config.log_level = 30  # warnings and errors only
wp.init()
wp.set_device("cpu")
