"""vid2gait.evaluate"""
