import time, numpy as np, rerun as rr
import cProfile, pstats
P=np.random.rand(95,3).astype(np.float32); Q=np.random.rand(95,4).astype(np.float32)
rr.Transform3D.columns(translation=P, quaternion=Q)
cProfile.run("for i in range(300): rr.Transform3D.columns(translation=P, quaternion=Q)", "/tmp/p2")
pstats.Stats("/tmp/p2").sort_stats("tottime").print_stats(12)
