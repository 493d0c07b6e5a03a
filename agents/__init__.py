"""Controllers for the flutter wing: the LQR laws and learned (PPO) policies.

The package is installed with the project; its laws arrive with the LQR and PPO issues.
Physics (``flutter_env``) never imports it.
"""
