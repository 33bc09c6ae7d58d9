"""Task files, paths and time profiles."""
