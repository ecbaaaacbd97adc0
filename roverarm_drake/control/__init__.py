"""The control law and its solvers: eq. 20-25, the QP, the solver registry, eq. 30 and the loop's linearization."""
