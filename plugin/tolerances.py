"""Tolerances and defaults, in one place.

Screen quantities are in pixels of the camera the stroke was drawn in; world lengths are
relative to the mesh's bounding-box diagonal unless stated otherwise.
"""

#: Segments of a filtered stroke shorter than this (pixels) are merged (paper 4.1).
MERGE_PX = 5.0

#: Half-width of the averaging filter window applied to raw strokes (paper 4.1): each interior
#: sample is replaced by the mean of itself and this many neighbours on each side.
AVERAGING_HALF_WIDTH = 1

#: Two screen samples closer than this (pixels) count as the same point.
DISTINCT_PX = 1e-9

#: Rows per chunk in the closest-point-on-polyline kernel (keeps the N x K work in cache).
CLOSEST_POINT_CHUNK = 16384

#: Relative tolerance used by tests and checks of "unchanged" geometry (times the diagonal).
GEOMETRY_RTOL = 1e-9
