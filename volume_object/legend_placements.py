"""Where a volume's colour legend may lie: a setting of the volume object (ui/properties.py
offers these), read into the render snapshot (export/snapshot.py) for the legend's drawing
(engine/legend.py). Plain names, no bpy."""

CORNERS = ('BOTTOM_RIGHT', 'BOTTOM_LEFT', 'TOP_RIGHT', 'TOP_LEFT')
# Where a legend may lie: in a corner (legends sharing one stack away from it), or anywhere,
# at a position given as fractions of the room the image leaves around the legend, so that
# every position keeps the whole legend inside the image's margins.
ANYWHERE = 'ANYWHERE'
PLACEMENTS = (*CORNERS, ANYWHERE)
