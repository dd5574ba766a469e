"""How a volume's file is read: the settings the import dialog asks for before the object
exists and the object keeps afterwards (its Cellcast Volume settings), defined once for both
(Blender properties are declared per class, so each declares them from these arguments; only
the object's take an update callback, which re-reads the file).
"""

READ_SETTINGS = {
    "split_tets": dict(
        name="Split into Tetrahedra",
        description="Split the hexahedra of a structured grid (PLOT3D) into 5 tetrahedra each",
        default=False,
    ),
    "cgns_base": dict(
        name="CGNS Base",
        description="The base (CGNSBase_t) of a CGNS file to read, by name; empty: the first",
    ),
    "cgns_solution": dict(
        name="CGNS Solution",
        description="The flow solution (FlowSolution_t) of the CGNS base to read, by name; empty: the first",
    ),
}
