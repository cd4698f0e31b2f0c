# An Open Job Description job template (https://github.com/OpenJobDescription/openjd-specifications,
# template schema 2023-09) for rendering frames of a USD stage with `covray render`: one task per
# frame, each a plain `covray render STAGE --frames N --resume` (so a task a farm retries, or a job
# resubmitted, skips the frames already written). The farm's scheduler does the distribution; no
# Dask is involved. Check it with `openjd check`, run it on one machine with `openjd run` (see
# docs/cluster.md). `covray` must be on the PATH of the machine that runs a task.
specificationVersion: jobtemplate-2023-09
name: "covray render {{RawParam.Stage}}"
description: Renders frames of a USD stage (or a SceneDesc JSON file) to multi-layer EXR with covray.
parameterDefinitions:
  - name: Stage
    type: PATH
    objectType: FILE
    dataFlow: IN
    description: The USD stage (.usd, .usda, .usdc, .usdz) or SceneDesc JSON file to render.
  - name: Output
    type: PATH
    objectType: FILE
    dataFlow: OUT
    description: Output EXR path with a frame token, e.g. /shots/sh010/render/sh010.####.exr
  - name: Frames
    type: STRING
    default: "1-24"
    description: Frames, as an OpenJD range expression (1-24, 1-24:2, 1,5,9).
  - name: Options
    type: STRING
    default: ""
    description: >-
      More `covray render` flags, split on spaces: --spp 256 --res 1920 1080 --camera /cam
      --integrator cpt --aov beauty,albedo --denoise --chunks 1 ...
steps:
  - name: Render
    parameterSpace:
      taskParameterDefinitions:
        - name: Frame
          type: INT
          range: "{{Param.Frames}}"
    script:
      embeddedFiles:
        - name: Run
          type: TEXT
          runnable: true
          data: |
            #!/usr/bin/env bash
            # $1 stage, $2 output pattern, $3 frame, $4 the extra flags (split on spaces on purpose).
            set -euo pipefail
            # shellcheck disable=SC2086
            exec covray render "$1" -o "$2" --frames "$3" --resume $4
      actions:
        onRun:
          command: "{{Task.File.Run}}"
          args: ["{{Param.Stage}}", "{{Param.Output}}", "{{Task.Param.Frame}}", "{{Param.Options}}"]
