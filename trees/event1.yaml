tree: event1
doc: >
  Pick 'n sort (all levels): clear the positive half-plane, large blocks to the arm's right (+x) and
  small blocks to its left (-x), all in the negative half-plane. Stacked blocks (level 3) come off the
  top of their stack first. Goal-seeking (achieve): after every move the camera looks again and the next
  block not in place is chosen from what it sees -- a grasp that missed, a block knocked out of its side or
  put back among the inputs are all just blocks not in place (3 failed attempts per block end the run).
params:
  # adaptive: only the hops the scene needs (the seed's fixed recipe takes ~5x the task-time bound: benchmarks/task_time.py)
  strategy: adaptive
  line_speed: {default: 0.4, type: float, min: 0.02, max: 2.0,
               doc: "speed (m/s) of the straight segments near blocks"}
  accel: {default: 1.0, type: float, min: 0.1, max: 8.0,
          doc: "multiple of the joint acceleration limits: the aggressiveness knob (see armbt sweep)"}
  close_margin: {default: "16 mm", type: float, unit: m, min: -0.02, max: 0.04,
                 doc: "how much wider than the block the fingers still are as the arm arrives at a grasp (the close starts on the way): the other knob of armbt sweep"}
goal: {event: event1}   # scored by the competition's rules (armbt.scoring)
root:
  sequence:
    - calibrate: {}
    - achieve:   # look, fix one block not sorted (an input, or one knocked onto the wrong side), look again
        child:
          sequence:
            - select_block: {where: {misplaced: {by_size: {}}}, order_by: distance, pickable: true,
                             strategy: $strategy, into: target}
            - pickup: {block: $target, strategy: $strategy, line_speed: $line_speed, accel: $accel,
                       close_margin: $close_margin}
            - plan_slot: {for: $target, layout: {by_size: {gap: 0.011}}, placeable: true, strategy: $strategy,
                          into: slot}
            - place: {at: $slot, strategy: $strategy, line_speed: $line_speed, accel: $accel}
