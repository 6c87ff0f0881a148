"""Writing results: the atomic result folder (`folder`)."""
