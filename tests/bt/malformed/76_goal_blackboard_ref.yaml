goal:
  layout: {stack: {at: $spot}}
root: success
