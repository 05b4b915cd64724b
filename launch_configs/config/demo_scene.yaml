# The demo's scene: the PlantStereo rig over a tomato plant, 10 pre-rendered frames (the plant turns).
seed: 7
scene: {plant: tomato}
frames: {count: 10}
