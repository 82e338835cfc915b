"""What the tests read of a stored notebook cell: whether nbval checks its output, and that output's text."""
MARK = "NBVAL_CHECK_OUTPUT"


def is_checked(cell) -> bool:
    """A code cell whose output nbval compares: the comment marker in its source, or the cell tag."""
    return cell["cell_type"] == "code" and (MARK in "".join(cell["source"]) or
                                            "nbval-check-output" in cell.get("metadata", {}).get("tags", []))


def output_text(cell, streams=("stdout", "stderr")) -> str:
    """The cell's text output: its streams named in `streams`, then its plain-text results, in order."""
    text = ""
    for o in cell.get("outputs", []):
        if o.get("output_type") == "stream":
            if o.get("name") in streams:
                text += "".join(o["text"])
        elif "text/plain" in o.get("data", {}):
            text += "".join(o["data"]["text/plain"])
    return text
