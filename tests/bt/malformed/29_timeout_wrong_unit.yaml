root:
  timeout: {seconds: "5 mm", child: success}
