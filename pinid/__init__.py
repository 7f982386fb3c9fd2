"""pinid: identify human walking controllers from perturbed-walking data."""
