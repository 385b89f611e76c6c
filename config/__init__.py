"""Shipped configuration: installed as the package ``uvsitl.defaults`` so the defaults travel with the wheel."""
