"""The video see-through pipeline: sources, variants, hybrid correction, overlay, measurement, recordings."""
