"""The Blender data a Cellcast volume object is made of: the object and its boundary mesh
with the list of the file's fields (blender_objects.py), and its transfer function, a colour
ramp hosted in a node group (transfer_function.py), with preset colour maps (colormaps.py),
and the wireframe drawn for it in Solid and Material Preview shading (wireframe.py).

Operators create and edit these; the properties read the ramp; the export reads them all.
"""
