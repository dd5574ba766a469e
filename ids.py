"""The names Blender knows Cellcast by, for every module that must say them."""

# The render engine's bl_idname: scene.render.engine, `blender -E CELLCAST`, panels' polls.
ENGINE_ID = "CELLCAST"
