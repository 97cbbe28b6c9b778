tree: event4
doc: >
  Stack 'em high (all levels): one rainbow stack per size in the negative half-plane, red at the
  bottom (large at (140, -110) mm, small at (-140, -110) mm), built in ROYGBV order. Stacked inputs
  (level 2) are first taken apart onto free spots of the positive half-plane. A grasp that misses
  re-detects and tries again; a block knocked off a stack is picked up again (it is "misplaced").
params:
  # adaptive: only the hops the scene needs (the seed's fixed recipe takes ~5x the task-time bound, #17)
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
    - name: unstack the inputs
      while:
        condition:
          sequence:
            - detect: {}
            - blocks_remaining: {where: {region: positive_half, level: [1, 2, 3, 4, 5]}}
        child:
          retry:
            attempts: 3
            child:
              selector:
                - unstack: {where: {region: positive_half}, region: positive_half, gap: "45 mm",
                            strategy: $strategy, line_speed: $line_speed, accel: $accel, close_margin: $close_margin}
                - sequence:
                    - {detect: {}, name: re-detect}
                    - failure: {reason: unstack failed - re-detected}
    - name: stack in rainbow order
      while:   # every block not yet on its stack: the inputs, and any knocked off a stack
        condition:
          sequence:
            - detect: {}
            - blocks_remaining: {where: {misplaced: {rainbow_stacks: {}}}}
        child:
          sequence:
            - retry:
                attempts: 3
                child:
                  selector:
                    - sequence:
                        - select_block: {where: {misplaced: {rainbow_stacks: {}}}, order_by: rainbow, into: target}
                        - pickup: {block: $target, strategy: $strategy, line_speed: $line_speed, accel: $accel,
                                   close_margin: $close_margin}
                    - sequence:   # missed: look again, then let retry try with the new block list
                        - {detect: {}, name: re-detect}
                        - failure: {reason: grasp failed - re-detected}
            - plan_slot: {for: $target, layout: {rainbow_stacks: {}}, into: slot}
            - place: {at: $slot, strategy: $strategy, line_speed: $line_speed, accel: $accel}
    - selector:   # the goal as the camera sees it: never SUCCESS with it unmet -- and looked at again
        # before it is declared unmet (one frame's noise once read a placed block as a distractor)
        - goal_met: {layout: {rainbow_stacks: {}}}
        - sequence:
            - detect: {}
            - goal_met: {layout: {rainbow_stacks: {}}}
