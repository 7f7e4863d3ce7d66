"""plant_exudyn"""
