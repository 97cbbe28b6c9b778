root:
  retry: {attempts: 2, child: [home, sleep]}
