"""fabrication package."""
