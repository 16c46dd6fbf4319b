buffer: -5
obstacles: []
