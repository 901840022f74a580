#!/usr/bin/env python3
"""Functions over 150 lines outside tests in the workspace's crates: exits 1 and names them.

A brace-matching scan of every `fn` in `crates/*/src` (files named tests.rs, `tests/` folders and
everything after a file's first top-level `#[cfg(test)]` are left out; strings and comments are
stripped before braces are counted). ARCHITECTURE.md's rule "no function outside tests over 150
lines" is checked by this script in .ci/run.
"""
import os
import re
import sys

LIMIT = 150
root = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "crates")
res=[]
for folder, _, fs in os.walk(root):
    if "/tests" in folder or "/target" in folder:
        continue
    for f in fs:
        if not f.endswith('.rs') or f=='tests.rs': continue
        p = os.path.join(folder, f); L=open(p).read().split('\n')
        intest=False
        i=0
        while i<len(L):
            l=L[i]
            if re.match(r'#\[cfg\(test\)\]', l):
                break
            m=re.match(r'\s*(pub(\([^)]*\))?\s+)?(const\s+)?(unsafe\s+)?(extern "C"\s+)?fn\s+(\w+)',l)
            if m:
                depth=0; started=False; j=i
                while j<len(L):
                    s=re.sub(r'"(\\.|[^"\\])*"','',L[j]); s=re.sub(r"'.'",'',s); s=s.split('//')[0]
                    if not started and ';' in s and '{' not in s: break
                    for c in s:
                        if c=='{': depth+=1; started=True
                        elif c=='}': depth-=1
                    if started and depth==0: break
                    j+=1
                n=j-i+1
                if started and n > LIMIT: res.append((n,p,i+1,m.group(6)))
                i=j+1 if started else i+1
                continue
            i+=1
for r in sorted(res, reverse=True):
    print(*r)
print(len(res), f"functions over {LIMIT} lines outside tests in {root}")
sys.exit(1 if res else 0)
