# Built-in SketchiMo skeleton profile: generic. Every joint is a 3-DoF ball joint with no limits
# and rigidity 1. detect_profile falls back to it for skeletons no other built-in recognises
# (for example the Truebones elephant, a quadruped).
profile: 1
name: generic
description: every joint a ball joint, no limits, rigidity 1
joints: []
