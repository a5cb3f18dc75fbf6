"""The barriers' map cells of a table's robots asked of the memory ahead of their reads, compiled.

A fleet's maps do not stay in the caches from one step to the next (a 200 x 300 float32
field a table: 15 MB for 64 tables), and a robot's read of its map waits on the memory.
The fleet step asks for the next table's cells (LLVM's ``llvm.prefetch``: a hint, which
changes no value) before it reads this table's, so that they arrive while it works on this
one: 64 tables of 16 robots, 3 % of the step.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from stack.compiled import aot_module, inner


def _prefetch_intrinsic() -> Callable[..., None]:
    """``prefetch(grid, row, col)``: ``grid[row, col]``'s cache line asked for, to be read."""
    from llvmlite import ir  # type: ignore[import-untyped]
    from numba import types
    from numba.core import cgutils
    from numba.extending import intrinsic

    @intrinsic
    def prefetch(typingctx: Any, grid: Any, row: Any, col: Any) -> Any:
        def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
            array_type = signature.args[0]
            array = context.make_array(array_type)(context, builder, args[0])
            pointer = cgutils.get_item_pointer(
                context, builder, array_type, array, [args[1], args[2]], wraparound=False
            )
            byte_pointer = ir.IntType(8).as_pointer()
            i32 = ir.IntType(32)
            hint = ir.FunctionType(ir.VoidType(), [byte_pointer, i32, i32, i32])
            function = cgutils.get_or_insert_function(builder.module, hint, "llvm.prefetch.p0")
            # a read (0), to be kept in every cache level (3), of data (1)
            builder.call(
                function,
                [
                    builder.bitcast(pointer, byte_pointer),
                    ir.Constant(i32, 0),
                    ir.Constant(i32, 3),
                    ir.Constant(i32, 1),
                ],
            )
            return context.get_dummy_value()

        return types.void(grid, row, col), codegen

    return prefetch


def _never_called(grid: Any, row: int, col: int) -> None:
    """Where the compiled module serves every kernel, no kernel runs as Python."""


prefetch: Callable[..., None] = _never_called if aot_module() is not None else _prefetch_intrinsic()


@inner
def prefetch_maps(grid, res, poses, r0, r1):
    """The cells of ``grid`` that :func:`stack.safety.barrier_kernel.map_readings` reads for
    robots ``r0 : r1`` of ``poses`` (R, 3), asked for (the two rows round each robot)."""
    rows, cols = grid.shape
    per_m = 1.0 / res  # a hint's cell may be one off: no division a robot
    if rows > 1:
        for r in range(r0, r1):
            col = min(max(int(poses[r, 0] * per_m - 0.5), 0), cols - 2)
            row = min(max(int(poses[r, 1] * per_m - 0.5), 0), rows - 2)
            prefetch(grid, row, col)
            prefetch(grid, row + 1, col)
