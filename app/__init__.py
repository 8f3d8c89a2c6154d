"""The arreg command line, pipeline, rendering, recordings and reports."""
