# The two-pursuer, two-evader example of the paper's section 5.1 (Table 2).
# Positions, capacities, rewards, wages, the common initial emotion and the two
# personalities are the paper's. Capacity is ignored by the paper in this example
# (evader 2's capacity 10 exceeds the team's 8).
name: paper-table2
emotions: [joy, anger, fear]
pursuers:
  - {pos: [30, 50], cap: 4, wage: 1, emotion: [0.8134, 0.6662, 0.6225],
     personality: [-0.2373, -0.6777, 0.5162, 0.7422, -0.2984]}
  - {pos: [50, 30], cap: 4, wage: 1, emotion: [0.8134, 0.6662, 0.6225],
     personality: [0.9759, -0.6591, -0.4844, -0.2064, -0.8520]}
evaders:
  - {pos: [50, 50], cap: 8, reward: 200}
  - {pos: [30, 30], cap: 10, reward: 230}
cost: {w_pursuit: 1, w_emotion: 1, w_distance: 0.5, w_wage: 0.5}
emotion_model: {preset: default}
