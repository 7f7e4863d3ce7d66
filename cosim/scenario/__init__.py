"""cosim/scenario"""
