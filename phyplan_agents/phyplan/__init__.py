"""PhyPlan itself: the agent, its planning (GFlowNet, soft-adaptive MCTS, GP correction), the PINN proxy.

``pinn/lab/`` builds MuJoCo skill scenes to generate PINN training data; it is the one part of the
agents that imports environment internals, and only for training, never while evaluated.
"""
