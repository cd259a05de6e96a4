"""Evaluation banks: reproducible, oracle-filtered starting states (package data)."""

from roboreel.banks.bank import (
    BankEntry,
    BankError,
    EvaluationBank,
    bank_key,
    build_command,
    entry_index,
    restore,
)

__all__ = ["BankEntry", "BankError", "EvaluationBank", "bank_key", "build_command", "entry_index", "restore"]
