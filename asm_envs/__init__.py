"""asm-envs: tilted-board scraping environments for learning sensor feedback models."""
