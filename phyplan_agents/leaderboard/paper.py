"""The paper's published figures (PhyPlan, AAAI-26, Table 1), shown beside ours in the leaderboard."""
from __future__ import annotations

#: The paper's Table 1: regret after 5 trials, (mean, SE) over its contexts.
PAPER_REGRET: dict[str, dict[str, tuple[float, float]]] = {
    "PhyPlan": {"Bounce": (0.08, 0.01), "Launch": (0.05, 0.01), "Slide": (0.29, 0.03), "Bridge": (0.15, 0.06),
                "Ricochet": (0.56, 0.10)},
    "MCTS Tool+Control": {"Bounce": (0.20, 0.01), "Launch": (0.17, 0.01), "Slide": (0.49, 0.05),
                          "Bridge": (0.42, 0.06), "Ricochet": (0.73, 0.09)},
    "Random": {"Bounce": (0.42, 0.04), "Launch": (0.40, 0.08), "Slide": (0.46, 0.07), "Bridge": (0.27, 0.03),
               "Ricochet": (1.53, 0.15)},
    "LLM": {"Bounce": (0.41, 0.07), "Launch": (0.40, 0.08), "Slide": (0.47, 0.08), "Bridge": (0.31, 0.06),
            "Ricochet": (1.90, 0.22)},
    "PPO": {"Bounce": (0.29, 0.05), "Launch": (0.35, 0.05), "Slide": (0.45, 0.08), "Bridge": (0.44, 0.03),
            "Ricochet": (1.11, 0.11)},
    "DQN": {"Bounce": (0.08, 0.02), "Launch": (0.36, 0.05), "Slide": (0.56, 0.10), "Bridge": (0.25, 0.06),
            "Ricochet": (0.83, 0.07)},
    "MBPO": {"Bounce": (0.48, 0.07), "Launch": (0.52, 0.10), "Slide": (0.58, 0.07), "Bridge": (0.63, 0.09),
             "Ricochet": (1.72, 0.17)},
}
#: The paper's joint tool+control reasoners (section 7); the others are control selectors.
PAPER_TOOLS = {"PhyPlan": "chooses", "MCTS Tool+Control": "chooses"}
