"""shadelab explore."""
