buffer: 10
obstacles:
  - {name: upside-down, box: [0, 0, 80, 10, 10, 20]}
