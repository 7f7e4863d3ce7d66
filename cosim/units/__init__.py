"""cosim/units"""
