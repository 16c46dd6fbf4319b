buffer: 10
obstacles: []
buildings: []
