"""Baseline planners of the paper's evaluation (Sec. VI): Boustrophedon, MCTS, With Prior."""
