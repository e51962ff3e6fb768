"""How to track a plan: the Controller protocol, LQR, gain-scheduled LQR, closed-loop simulation."""
