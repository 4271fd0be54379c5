"""Final comparison map T (doc §6) with run-estimated tube constants; checks it dominates the run."""
import numpy as np, pickle, math
st = pickle.load(open("/tmp/sdc/steps.pkl","rb")); d = pickle.load(open("/tmp/sdc/run1.pkl","rb"))
r0=0.4; gam=(1-2*r0)/(1-r0); k0=r0/(1-r0); sig,om,h=-4.0,4.0,1e-3; z=abs(sig)*h; beta=(1-math.exp(-z))/z; ez=math.exp(-z)
A=lambda key: np.array([s[key] for s in st]); K=len(st)
mi = np.array([s["Minv"] for s in st]).max(0); rhob=A("rho").max()
C=dict(psip=A("psip").max(), psimin=A("psi").min(), dpsi=A("dpsi").max())
g=math.sqrt(1+rhob); pm=1/((1+r0)*(1+rhob)); pp=1/((1-r0)*(1-rhob)); lam=max(abs(ez-beta*pm),abs(ez-beta*pp)); mbar=pm/gam-1
q2=h*h*beta*beta*om**2
def H(X,Xi,psip): return max(lam*X+h*beta*(om**2*Xi+psip), ez*X+h*beta*(om**2*Xi+C["dpsi"]-mbar*C["psimin"]))
def T(X,Xi,psip=C["psip"]):
    Y=max(X, H(X,Xi,psip)/(1-q2)); return g*(H(X,Xi,psip)+q2*Y), g*(ez*Xi+h*beta*Y), Y
def box(psip):
    den=1-g*lam-g*q2*(1+g/(1-g*ez)); X=g*h*beta*psip/den; return X, g*h*beta*X/(1-g*ez), den
Xinf,Xiinf,den=box(C["psip"])
print(f"lam_u={lam:.6f} g={g:.8f} 1-g e^-z={1-g*ez:.3e} denominator={den:.6f} (gamma={gam:.4f})")
print(f"X_inf={Xinf:.5g} Xi_inf={Xiinf:.4g}; check fixed point: T(box)={T(Xinf,Xiinf)[:2]}")
Mcond=h*beta*(C["psip"]+mbar*C["psimin"]-C["dpsi"]) - (ez-lam)*Xinf
print(f"(M_inf) slack = {Mcond:.4g} (>=0 needed);  b_i,inf = sqrt(m_i) X_inf/|sigma| = {np.round(np.sqrt(mi)*Xinf/abs(sig),5)}")
print("leading order h psi+/(gamma - h(|s|/2+w^2/|s|)) =", h*C["psip"]/(gam-h*(abs(sig)/2+om**2/abs(sig))))
X=st[0]["X0"]; Xi=0.0; b=np.abs(d["e"][0]).copy(); Xs=[]; bmax=[]; N=None
Xe,Xie,_=box(1.01*C["psip"])
for k in range(K):
    Xn,Xin,Y=T(X,Xi); S=np.sqrt(mi)*Y; bn=ez*b+h*beta*S; bmax.append(np.maximum(b,bn)); b=bn
    Xs.append(X); X,Xi=Xn,Xin
    if N is None and X<=Xe and Xi<=Xie: N=k+1
Xs=np.array(Xs); bmax=np.array(bmax); e=np.abs(d["e"][:K*10]).reshape(K,10,6).max(1)
print("X_k >= |x_k| all k:", bool(np.all(Xs>=A("X0")-1e-12)), "; entry into B_inf(eps=1%) at step N =", N)
print("per-joint bound holds all t:", bool(np.all(bmax>=e)), "; max |e_i|/b_i:", np.round((e/bmax).max(0),4))
print("max_t b_i(t):", np.round(bmax.max(0),4)); print("b_i(3 s):", np.round(bmax[-1],5))
print("actual max |e_i| t in [1,3]:", np.round(e[K//3:].max(0),6), " ratio:", np.round(e[K//3:].max(0)/(np.sqrt(mi)*Xinf/abs(sig)),4))
