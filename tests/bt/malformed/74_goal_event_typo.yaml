goal: {event: evnet1}
root: success
