"""Rational polynomial camera models (RPC00B): read, evaluate, fit, compensate, orthorectify."""

from .model import Rpc

__all__ = ["Rpc"]
