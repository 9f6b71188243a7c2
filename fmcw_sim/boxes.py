"""Label boxes and truth rows: named columns, class names and ids, per-frame
selection, box masks (optionally dilated), and the wrap split of a span on a circular
axis (Doppler at +-v_max; a complex ADC's range).
See :mod:`fmcw_sim._src.boxes`."""

from ._src.boxes import (BOX_COLUMNS, CLASSES, TARGET_COLUMNS, Box, Truth, box_mask, class_id, class_name,
                         empty_boxes, empty_targets, frame_rows, validate_boxes, wrap_doppler_span,
                         wrap_span)

__all__ = ["BOX_COLUMNS", "CLASSES", "TARGET_COLUMNS", "Box", "Truth", "box_mask", "class_id", "class_name",
           "empty_boxes", "empty_targets", "frame_rows", "validate_boxes", "wrap_doppler_span",
           "wrap_span"]
