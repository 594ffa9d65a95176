"""Prompts, language-model clients, response cache and the offline embedding scorer (paper 3.3)."""

