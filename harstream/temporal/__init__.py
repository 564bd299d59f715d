"""When each place is used: per-HAR time series of dwell and observed seconds per bin of
wall-clock time, periodic models fitted on the observed bins only, and their scores."""
