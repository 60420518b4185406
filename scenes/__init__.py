"""Scene files (TOML) and the surface builders of the paper's case studies."""
