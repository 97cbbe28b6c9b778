tree: teach_repeat_swap
doc: >
  Seed §II teach and repeat: swap the blocks at (-100, 225) mm and (100, 225) mm through (250, 75) mm by
  replaying a recording, `cycles` times. In the sim run it with the swap scene:
  armbt run trees/teach_repeat_swap.yaml --scene trees/teach/swap_scene.yaml --param cycles=10
  (the recording was made with `armbt teach --from-targets trees/teach/swap_targets.yaml`; on the real
  arm record your own with `armbt teach --port PORT --out my_swap.yaml` and pass --param recording=...).
params:
  cycles: 2
  recording: teach/swap.yaml
root:
  sequence:
    - home: {}
    - repeat:
        count: $cycles
        child:
          replay: {file: $recording}
