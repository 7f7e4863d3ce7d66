"""cosim/observers"""
