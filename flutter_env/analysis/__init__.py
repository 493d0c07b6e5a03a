"""Analyses and designs on the model: the paper's LQR laws, sampling, the rms response in
turbulence, the gust filters."""
