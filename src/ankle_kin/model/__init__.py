"""The method of Pontius & Kim (2021), in the paper's symbols.

=================  ==========================  ==============================================
paper              code                        meaning
=================  ==========================  ==============================================
G, A, B, V         ``_G``, ``_A``, ``_B``,     lab; reference segment (shank); moving segment
                   ``_V``                      (foot); the virtual frame carried by A
^G R_A, ^G A       ``R_G_A``, ``t_G_A``        pose of A in G per frame (eq. 1 / least squares)
^A P, ^A Q, ^A R   ``P_A``, ``Q_A``, ``R_A``   virtual points in A (the paper's ^A P = ^G P - ^G A
                                               forgets the rotation: we use R_G_A^T (p_G - t_G_A))
^A O               ``O_A``                     foot of the perpendicular from R to PQ (eqs. 2-4)
^A R_V             ``R_A_V``                   V's axes in A (eq. 5)
^V R_B             ``R_V_B``                   eq. 9 / 10: R_V_A @ R_A_G @ R_G_B
^B R_B'            ``R_B0_B``                  B's rotation since neutral (paper: global form)
^V R_V'            ``R_net_V``                 net rotation since neutral in V (eq. 11)
alpha, beta,       ``alpha``, ``beta``,        R_net_V = Rz(gamma) Ry(beta) Rx(alpha) (eq. 12)
gamma                ``gamma``
theta, ^V m        ``theta``, ``axis_V``       helical angle and axis of R_net_V
=================  ==========================  ==============================================
"""
