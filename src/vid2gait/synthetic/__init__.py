"""vid2gait.synthetic"""
