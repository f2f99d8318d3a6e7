<node id="1" x="14" y="36" theta="0" c11="1e-4" c12="0" c13="0" c21="0" c22="2e-4" c23="0" c31="0" c32="0" c33="3e-4"/>
<edge startVertexID="1" endVertexID="9" successProb="1" cost="1"/>
