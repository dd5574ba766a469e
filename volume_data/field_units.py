"""A field's units where its file says them: many writers (Tecplot, Fluent's and STAR-CCM+'s
exports, solvers' VTK output) name a field with its units after it, "temperature [K]" or
"p (Pa)"; none of the formats read here stores units apart from the name."""

import re

_WITH_UNITS = re.compile(r"\s*(?P<name>.*?\S)\s*(?:\[(?P<bracket>[^\[\]]+)\]|\((?P<paren>[^()]+)\))\s*")


def split_units(field):
    """(name, units) of the field's name: ("temperature", "K") for "temperature [K]" or
    "temperature (K)"; (field, "") when it names no units."""
    found = _WITH_UNITS.fullmatch(field)
    if found is None:
        return field, ""
    return found["name"], (found["bracket"] or found["paren"]).strip()
