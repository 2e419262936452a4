"""What a run leaves behind: summary metrics, figures, videos and atomic files."""
