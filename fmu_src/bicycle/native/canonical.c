/*
 * canonical.c - Meijaard's canonical matrices M, C1, K0, K2 in closed form (Meijaard et al. 2007,
 * Appendix A, eqs. A1-A27), for the rider's LQR without numpy.
 *
 * bicycle.linear gets the same matrices by linearizing the nonlinear model (complex-step
 * derivatives of eom.Whipple); the two agree to about 1e-14 relative, and both equal the
 * benchmark's published matrices (tests/test_native.py).  The canonical matrices are the same in
 * Meijaard's sign convention (lean and steer positive to the right) and the project's (both to
 * the left): flipping both coordinates and both torques leaves them unchanged.
 */
#include "kernel.h"

#include <math.h>

/* p: the 26 parameters in bicycle.parameters order; out: M, C1, K0, K2, each 2 x 2 row-major. */
void bk_canonical(const double *p, double *out)
{
    const double w = p[0], c = p[1], lam = p[2], rR = p[4], mR = p[5], IRxx = p[6], IRyy = p[7];
    const double xB = p[8], zB = p[9], mB = p[10], IBxx = p[11], IBzz = p[13], IBxz = p[14];
    const double xH = p[15], zH = p[16], mH = p[17], IHxx = p[18], IHzz = p[20], IHxz = p[21];
    const double rF = p[22], mF = p[23], IFxx = p[24], IFyy = p[25];
    const double sl = sin(lam), cl = cos(lam);
    /* the whole bicycle (A1-A6) */
    const double mT = mR + mB + mH + mF;
    const double xT = (xB * mB + xH * mH + w * mF) / mT;
    const double zT = (-rR * mR + zB * mB + zH * mH - rF * mF) / mT;
    const double ITxx = IRxx + IBxx + IHxx + IFxx + mR * rR * rR + mB * zB * zB + mH * zH * zH + mF * rF * rF;
    const double ITxz = IBxz + IHxz - mB * xB * zB - mH * xH * zH + mF * w * rF;
    const double ITzz = IRxx + IBzz + IHzz + IFxx + mB * xB * xB + mH * xH * xH + mF * w * w;
    /* the front assembly (A7-A15) */
    const double mA = mH + mF;
    const double xA = (xH * mH + w * mF) / mA;
    const double zA = (zH * mH - rF * mF) / mA;
    const double IAxx = IHxx + IFxx + mH * (zH - zA) * (zH - zA) + mF * (rF + zA) * (rF + zA);
    const double IAxz = IHxz - mH * (xH - xA) * (zH - zA) + mF * (w - xA) * (rF + zA);
    const double IAzz = IHzz + IFxx + mH * (xH - xA) * (xH - xA) + mF * (w - xA) * (w - xA);
    const double uA = (xA - w - c) * cl - zA * sl;
    const double IAll = mA * uA * uA + IAxx * sl * sl + 2.0 * IAxz * sl * cl + IAzz * cl * cl;
    const double IAlx = -mA * uA * zA + IAxx * sl + IAxz * cl;
    const double IAlz = mA * uA * xA + IAxz * sl + IAzz * cl;
    /* the trail ratio and the gyroscopic terms (A16-A20) */
    const double mu = c / w * cl;
    const double SR = IRyy / rR, SF = IFyy / rF, ST = SR + SF;
    const double SA = mA * uA + mu * mT * xT;
    double *M = out, *C1 = out + 4, *K0 = out + 8, *K2 = out + 12;
    /* (A21-A27) */
    M[0] = ITxx;
    M[1] = IAlx + mu * ITxz;
    M[2] = M[1];
    M[3] = IAll + 2.0 * mu * IAlz + mu * mu * ITzz;
    K0[0] = mT * zT;
    K0[1] = -SA;
    K0[2] = -SA;
    K0[3] = -SA * sl;
    K2[0] = 0.0;
    K2[1] = (ST - mT * zT) * cl / w;
    K2[2] = 0.0;
    K2[3] = (SA + SF * sl) * cl / w;
    C1[0] = 0.0;
    C1[1] = mu * ST + SF * cl + ITxz * cl / w - mu * mT * zT;
    C1[2] = -(mu * ST + SF * cl);
    C1[3] = IAlz * cl / w + mu * (SA + ITzz * cl / w);
}
