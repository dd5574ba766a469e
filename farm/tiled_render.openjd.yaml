# Cellcast: each frame rendered as Tiles bands of rows by separate workers, then assembled
# into the frame's file (every part and channel of a multilayer EXR, or a PNG), bit for bit
# the frame a single worker renders. Open Job Description (the job format AWS Deadline Cloud
# runs); `openjd run farm/tiled_render.openjd.yaml --step AssembleFrames --run-dependencies
# -p BlendFile=... -p Output=...` runs it on one machine (README, "Render farms").
specificationVersion: 'jobtemplate-2023-09'
name: Cellcast tiled render
parameterDefinitions:
- name: BlendFile
  type: PATH
  objectType: FILE
  dataFlow: IN
  description: The .blend to render (its volume files beside it, or packed with it)
- name: Output
  type: STRING
  description: >-
    The frames' output path as Blender's -o takes it, with # for the frame number
    (e.g. /farm/out/frame_####); tile K of a frame is written to it with _tileK appended
- name: Frames
  type: STRING
  default: '1-3'
  description: The frames to render, as a range expression (1-10, 1-10:2, 1,3,7)
- name: Tiles
  type: INT
  default: 4
  minValue: 1
  description: Bands of rows each frame is split into (whole blocks of the output codec's rows)
- name: TileIndices
  type: STRING
  default: '0-3'
  description: Every tile, 0 to Tiles - 1 (OpenJD ranges cannot be computed from Tiles)
- name: Extension
  type: STRING
  default: '.exr'
  allowedValues: ['.exr', '.png']
  description: The file extension the scene's output format writes
- name: Blender
  type: STRING
  default: blender
  description: >-
    The workers' Blender executable, a command on their PATH or a full path (any Blender
    Cellcast supports, with the extension installed: the tiles and their assembly run in it)
steps:
- name: RenderTiles
  parameterSpace:
    taskParameterDefinitions:
    - name: Frame
      type: INT
      range: '{{Param.Frames}}'
    - name: Tile
      type: INT
      range: '{{Param.TileIndices}}'
  script:
    actions:
      onRun:
        command: '{{Param.Blender}}'
        args: ['-b', '{{Param.BlendFile}}', '--factory-startup', '--addons', 'bl_ext.user_default.cellcast',
               '-E', 'CELLCAST', '-o', '{{Param.Output}}_tile{{Task.Param.Tile}}', '-f', '{{Task.Param.Frame}}',
               '--', '--cellcast-tile', '{{Task.Param.Tile}}/{{Param.Tiles}}']
- name: AssembleFrames
  dependencies:
  - dependsOn: RenderTiles
  parameterSpace:
    taskParameterDefinitions:
    - name: Frame
      type: INT
      range: '{{Param.Frames}}'
  script:
    actions:
      onRun:
        command: '{{Param.Blender}}'
        args: ['-b', '--factory-startup', '--addons', 'bl_ext.user_default.cellcast', '--python-exit-code', '1',
               '--python-expr', 'from bl_ext.user_default.cellcast.engine import tiles; tiles.main()',
               '--', '{{Param.Output}}', '{{Task.Param.Frame}}', '{{Param.Tiles}}', '{{Param.Extension}}']
