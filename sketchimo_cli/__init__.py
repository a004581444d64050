"""sketchimo: batch sketch-based motion editing of BVH clips."""

__version__ = "0.1.0"
