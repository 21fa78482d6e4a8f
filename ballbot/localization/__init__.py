"""Court-line Monte Carlo localization (paper §IV): motion and observation models, the filter."""
