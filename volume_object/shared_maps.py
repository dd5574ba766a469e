"""Colour maps shared per field, as ParaView shares one lookup table per array: volume
objects that show the same field (and association) and share their colour map (on by
default) use one transfer function node group, so an edit of its colours or opacity shows
on all of them, and their renders map one automatic range, the union of theirs
(export/snapshot.py), so a colour means one value across objects and a .vtm's blocks.
*Share Colour Map* off gives an object a copy of its own. A manual range is each object's.
"""

import bpy

from . import transfer_function


def share_key(settings):
    """What objects sharing a colour map have in common, or None for one that does not share."""
    if not settings.share_colour_map or not settings.field:
        return None
    return (settings.field, settings.field_association)


def _peers(obj):
    """The other volume objects sharing `obj`'s colour map (a transfer function among them)."""
    key = share_key(obj.cellcast)
    return [
        other
        for other in bpy.data.objects
        if other is not obj
        and other.cellcast.is_volume
        and key is not None
        and share_key(other.cellcast) == key
        and other.cellcast.transfer_function is not None
    ]


def _users(group, obj):
    return [other for other in bpy.data.objects if other is not obj and other.cellcast.transfer_function == group]


def assign_transfer_function(obj):
    """Give `obj` the transfer function it should show: its peers' when it shares a colour map
    with any; else its own, a copy when others use the one it has (a field's map it left, or
    stopped sharing), a new one when it has none."""
    settings = obj.cellcast
    peers = _peers(obj)
    group = settings.transfer_function
    if peers:
        if group != peers[0].cellcast.transfer_function:
            settings.transfer_function = peers[0].cellcast.transfer_function
    elif group is None:
        settings.transfer_function = transfer_function.new_transfer_function(f"{obj.name} Transfer Function")
    elif _users(group, obj):
        settings.transfer_function = group.copy()
        settings.transfer_function.name = f"{obj.name} Transfer Function"
