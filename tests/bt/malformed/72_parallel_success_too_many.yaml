root:
  parallel: {success: 3, children: [success, running]}
