"""MuJoCo simulation of tilted-board scraping."""
