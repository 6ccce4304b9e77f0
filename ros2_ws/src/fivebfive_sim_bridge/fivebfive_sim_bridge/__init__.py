"""Headless PyBullet simulation bridge for the KUKA youBot arm."""
