"""The scalar bar (a volume's colour legend) and the time label drawn over the image: what
they say and where they lie (bar.py: the layout, ticks and label formats, in pure numpy) and
their text (font.py: Blender's UI font through blf, a bitmap font where blf cannot draw).
Below every room that draws or offers them: the snapshot (export/) reads the settings into
them, the engine draws them in F12 and the viewport, the panels (ui/) offer their choices."""
