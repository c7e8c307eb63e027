"""rigdaq package."""
