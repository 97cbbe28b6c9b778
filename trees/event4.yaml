tree: event4
doc: >
  Stack 'em high (all levels): one rainbow stack per size in the negative half-plane, red at the
  bottom (large at (140, -110) mm, small at (-140, -110) mm), built in ROYGBV order. Stacked inputs
  (level 2) are first taken apart onto free spots of the positive half-plane. Goal-seeking (achieve): every
  round looks and fixes one discrepancy -- a block knocked off a stack, a stack whose base moved (what stands
  on its site goes out of the way, then the stack is built again from red), a grasp that missed.
params:
  # adaptive: only the hops the scene needs (the seed's fixed recipe takes ~5x the task-time bound: benchmarks/task_time.py)
  strategy: adaptive
  line_speed: {default: 0.4, type: float, min: 0.02, max: 2.0,
               doc: "speed (m/s) of the straight segments near blocks"}
  accel: {default: 1.0, type: float, min: 0.1, max: 8.0,
          doc: "multiple of the joint acceleration limits: the aggressiveness knob (see armbt sweep)"}
  close_margin: {default: "16 mm", type: float, unit: m, min: -0.02, max: 0.04,
                 doc: "how much wider than the block the fingers still are as the arm arrives at a grasp (the close starts on the way): the other knob of armbt sweep"}
goal: {event: event4}   # scored by the competition's rules (armbt.scoring)
root:
  sequence:
    - calibrate: {}
    - achieve:   # look, fix one discrepancy, look again, until both rainbow stacks hold as seen
        child:
          if:
            condition:   # a stacked input: take its top off first
              blocks_remaining: {where: {region: positive_half, level: [1, 2, 3, 4, 5]}}
            then:
              unstack: {where: {region: positive_half}, region: positive_half, gap: "45 mm",
                        strategy: $strategy, line_speed: $line_speed, accel: $accel, close_margin: $close_margin}
            else:
              sequence:   # a wrong block on a stack's site first, then the next colour (rainbow_stacks' order)
                - select_block: {where: {misplaced: {rainbow_stacks: {}}}, order_by: rainbow, into: target}
                - pickup: {block: $target, strategy: $strategy, line_speed: $line_speed, accel: $accel,
                           close_margin: $close_margin}
                - plan_slot: {for: $target, layout: {rainbow_stacks: {}}, into: slot}
                - place: {at: $slot, strategy: $strategy, line_speed: $line_speed, accel: $accel}
