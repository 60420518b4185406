"""warpgrid: progressive grid generation on free-form surfaces, on NVIDIA Warp."""
