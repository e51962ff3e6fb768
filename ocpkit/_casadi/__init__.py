"""CasADi helpers every layer uses: calls on pinned numpy buffers, the compiled-code cache."""
