"""Capture strokes where artists draw: SVG drawing templates and drawings, Blender scenes.

Each capture reads a drawing made elsewhere and writes an ordinary stroke spec (with a
`capture:` block saying where it came from); nothing here is on the edit path.
"""
