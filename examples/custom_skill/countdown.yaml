tree: countdown
doc: count down, then check the flag the skill wrote
imports: [my_skills]
params: {from: 4, tick: "250 ms"}
root:
  sequence:
    - count_down: {start: $from, every: $tick, into: go}
    - check: {key: go}
