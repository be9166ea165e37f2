# Section 5.2 of the paper: 10 pursuers, 5 evaders, emotional vs rational robots.
#
# The paper gives the 5.2 start positions only in a figure (Fig. 5) and lists no
# capacities, rewards, wages or personalities, so THIS SCENARIO IS OUR OWN, not the
# paper's. It was made by (allocopt 0.1.0):
#
#   import allocopt
#   s = allocopt.random_scenario(10, 5, rng=52)     # model.md section 10 distributions
#   positions rounded to 0.1, wages and rewards to 0.01 / 1, personalities to 4 decimals;
#   every pursuer given the section 5.1 initial emotion [0.8134, 0.6662, 0.6225]
#   (the paper: "the initial emotion of all pursuers are the same").
#
# Total pursuer capacity 35 >= total evader capacity 25 (eq. 14). Weights as in 5.1.
# Emotional robots:  allocopt run --scenario benchmarks/scenarios/section52_10x5.yaml \
#                      --formulation hungarian
# Rational robots:   ... --cost w_emotion=0

name: section52-10x5
emotions: [joy, anger, fear]
pursuers:
  - {pos: [46.3, 29.7], cap: 5, wage: 1.44, emotion: [0.8134, 0.6662, 0.6225],
     personality: [-0.5985, -0.2159, -0.8618, -0.5792, 0.6368]}
  - {pos: [40.5, 20.9], cap: 1, wage: 1.98, emotion: [0.8134, 0.6662, 0.6225],
     personality: [0.4916, -0.1661, 0.9917, -0.6869, 0.8022]}
  - {pos: [46, 28.3], cap: 4, wage: 1.39, emotion: [0.8134, 0.6662, 0.6225],
     personality: [-0.5912, 0.2847, 0.2757, -0.7082, 0.5372]}
  - {pos: [10.3, 49.5], cap: 5, wage: 1.29, emotion: [0.8134, 0.6662, 0.6225],
     personality: [-0.7013, 0.0574, 0.5066, 0.5792, 0.109]}
  - {pos: [22.8, 3.1], cap: 4, wage: 1.27, emotion: [0.8134, 0.6662, 0.6225],
     personality: [0.9678, 0.3627, -0.504, 0.5849, 0.4845]}
  - {pos: [29.1, 4.4], cap: 4, wage: 0.64, emotion: [0.8134, 0.6662, 0.6225],
     personality: [0.3524, -0.4678, -0.388, 0.2632, 0.6345]}
  - {pos: [48.3, 33.9], cap: 5, wage: 1.77, emotion: [0.8134, 0.6662, 0.6225],
     personality: [0.4919, -0.1543, 0.7368, 0.2503, -0.7917]}
  - {pos: [31.5, 38.8], cap: 5, wage: 1.3, emotion: [0.8134, 0.6662, 0.6225],
     personality: [0.3101, -0.17, 0.9143, -0.0828, -0.4084]}
  - {pos: [48.3, 40.6], cap: 1, wage: 1.28, emotion: [0.8134, 0.6662, 0.6225],
     personality: [0.2345, -0.4606, -0.2702, -0.7843, -0.0711]}
  - {pos: [45.2, 31.8], cap: 1, wage: 1.15, emotion: [0.8134, 0.6662, 0.6225],
     personality: [-0.4047, 0.4618, -0.4213, 0.0481, -0.5312]}
evaders:
  - {pos: [14.8, 37], cap: 4, reward: 264}
  - {pos: [7.1, 49.3], cap: 7, reward: 168}
  - {pos: [13.2, 17.2], cap: 4, reward: 270}
  - {pos: [23.3, 22.6], cap: 4, reward: 180}
  - {pos: [46.4, 18.6], cap: 6, reward: 238}
cost: {w_pursuit: 1, w_emotion: 1, w_distance: 0.5, w_wage: 0.5}
emotion_model: {preset: default}
