"""Case files: schema, TOML loading with overrides, and the generated reference."""
from .loading import CaseError, case_from_dict, case_from_toml, case_to_toml, load_case
from .schema import Case

__all__ = ["Case", "CaseError", "case_from_dict", "case_from_toml", "case_to_toml", "load_case"]
