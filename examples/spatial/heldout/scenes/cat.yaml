start: [-0.08, -0.06, -0.15]
goal: [0.08, 0.07, -0.15]
duration: 3.511
frame: PSM1_base
obstacles:
- class: cat
  position: [-0.0010143004787468853, -0.0023560866788826383, -0.13829213283695294]
