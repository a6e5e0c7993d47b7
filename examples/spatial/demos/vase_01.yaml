trajectory: vase_01.csv
frame: PSM1_base
obstacles:
- class: vase
  position:
  - -0.01798493936090699
  - -0.021858823185453582
  - -0.13838252924956332
