root:
  timeout: {seconds: 2, children: [success]}
