"""vid2gait.render"""
