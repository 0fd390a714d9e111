"""The PINN data lab: MuJoCo skill scenes (swing, throw, slide) that generate training data, and the trainer."""
