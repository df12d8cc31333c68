"""Helpers shared by the impsph study and benchmark tools."""
