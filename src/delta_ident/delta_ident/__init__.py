"""Bag recording (delta_recorder), PSO and least-squares identification of the dynamic model, and PSO gain tuning."""
