<?xml version="1.0"?>
<opencv_storage>
<cascade>
  <stageType>BOOST</stageType>
  <featureType>HAAR</featureType>
  <height>24</height>
  <width>18</width>
  <stageParams>
    <boostType>GAB</boostType>
    <minHitRate>0.995</minHitRate>
    <maxFalseAlarm>0.4</maxFalseAlarm>
    <weightTrimRate>1.</weightTrimRate>
    <maxDepth>1</maxDepth>
    <maxWeakCount>60</maxWeakCount></stageParams>
  <featureParams>
    <maxCatCount>0</maxCatCount>
    <featSize>1</featSize>
    <mode>BASIC</mode></featureParams>
  <stageNum>11</stageNum>
  <stages>
    <!-- stage 0 -->
    <_>
      <maxWeakCount>2</maxWeakCount>
      <stageThreshold>-0.365784496</stageThreshold>
      <weakClassifiers>
        <_>
          <internalNodes>
            0 -1 0 0.0181174316</internalNodes>
          <leafValues>
            -0.92344594 0.807551563</leafValues></_>
        <_>
          <internalNodes>
            0 -1 1 -0.030245956</internalNodes>
          <leafValues>
            0.557761431 -0.88139528</leafValues></_>
      </weakClassifiers></_>
    <!-- stage 1 -->
    <_>
      <maxWeakCount>5</maxWeakCount>
      <stageThreshold>-1.81479704</stageThreshold>
      <weakClassifiers>
        <_>
          <internalNodes>
            0 -1 2 -0.0507086813</internalNodes>
          <leafValues>
            0.71400851 -0.755148709</leafValues></_>
        <_>
          <internalNodes>
            0 -1 3 -0.0316443294</internalNodes>
          <leafValues>
            0.686021507 -0.669399023</leafValues></_>
        <_>
          <internalNodes>
            0 -1 4 0.0230128095</internalNodes>
          <leafValues>
            -0.560759604 0.711488545</leafValues></_>
        <_>
          <internalNodes>
            0 -1 5 -0.0125642847</internalNodes>
          <leafValues>
            0.602416515 -0.569969773</leafValues></_>
        <_>
          <internalNodes>
            0 -1 6 0.0226547364</internalNodes>
          <leafValues>
            -0.728577077 0.469471782</leafValues></_>
      </weakClassifiers></_>
    <!-- stage 2 -->
    <_>
      <maxWeakCount>5</maxWeakCount>
      <stageThreshold>-0.84466666</stageThreshold>
      <weakClassifiers>
        <_>
          <internalNodes>
            0 -1 7 -0.047406476</internalNodes>
          <leafValues>
            0.766412735 -0.60625577</leafValues></_>
        <_>
          <internalNodes>
            0 -1 8 0.0106051527</internalNodes>
          <leafValues>
            -0.588518798 0.535299718</leafValues></_>
        <_>
          <internalNodes>
            0 -1 9 -0.0419734642</internalNodes>
          <leafValues>
            0.620754898 -0.488505423</leafValues></_>
        <_>
          <internalNodes>
            0 -1 10 -0.031368278</internalNodes>
          <leafValues>
            0.385624528 -0.720641196</leafValues></_>
        <_>
          <internalNodes>
            0 -1 11 -0.0614522807</internalNodes>
          <leafValues>
            0.45308882 -0.628194988</leafValues></_>
      </weakClassifiers></_>
    <!-- stage 3 -->
    <_>
      <maxWeakCount>8</maxWeakCount>
      <stageThreshold>-1.35502994</stageThreshold>
      <weakClassifiers>
        <_>
          <internalNodes>
            0 -1 12 0.0540262088</internalNodes>
          <leafValues>
            -0.744779527 0.602368236</leafValues></_>
        <_>
          <internalNodes>
            0 -1 13 -0.0239318646</internalNodes>
          <leafValues>
            0.409246355 -0.696575165</leafValues></_>
        <_>
          <internalNodes>
            0 -1 14 0.0229707807</internalNodes>
          <leafValues>
            -0.629314661 0.435696214</leafValues></_>
        <_>
          <internalNodes>
            0 -1 15 -0.0275780186</internalNodes>
          <leafValues>
            0.428179592 -0.513377845</leafValues></_>
        <_>
          <internalNodes>
            0 -1 16 -0.00987498276</internalNodes>
          <leafValues>
            0.535825074 -0.342151761</leafValues></_>
        <_>
          <internalNodes>
            0 -1 17 0.0790428817</internalNodes>
          <leafValues>
            -0.303254843 0.559523225</leafValues></_>
        <_>
          <internalNodes>
            0 -1 18 0.0114123635</internalNodes>
          <leafValues>
            -0.314102232 0.738863051</leafValues></_>
        <_>
          <internalNodes>
            0 -1 19 0.00778779387</internalNodes>
          <leafValues>
            -0.449007392 0.384290576</leafValues></_>
      </weakClassifiers></_>
    <!-- stage 4 -->
    <_>
      <maxWeakCount>10</maxWeakCount>
      <stageThreshold>-1.00526536</stageThreshold>
      <weakClassifiers>
        <_>
          <internalNodes>
            0 -1 20 0.0529491901</internalNodes>
          <leafValues>
            -0.477092385 0.608313382</leafValues></_>
        <_>
          <internalNodes>
            0 -1 21 0.0126086585</internalNodes>
          <leafValues>
            -0.435234666 0.59790504</leafValues></_>
        <_>
          <internalNodes>
            0 -1 22 -0.0150062712</internalNodes>
          <leafValues>
            0.421198905 -0.485691398</leafValues></_>
        <_>
          <internalNodes>
            0 -1 23 0.00409945287</internalNodes>
          <leafValues>
            -0.628381073 0.282896221</leafValues></_>
        <_>
          <internalNodes>
            0 -1 24 -0.0389202274</internalNodes>
          <leafValues>
            0.366655469 -0.509137511</leafValues></_>
        <_>
          <internalNodes>
            0 -1 25 0.0371553376</internalNodes>
          <leafValues>
            -0.643561363 0.268662691</leafValues></_>
        <_>
          <internalNodes>
            0 -1 26 0.00908277277</internalNodes>
          <leafValues>
            -0.26763767 0.773994923</leafValues></_>
        <_>
          <internalNodes>
            0 -1 27 -0.005833684</internalNodes>
          <leafValues>
            -0.792002499 0.23288168</leafValues></_>
        <_>
          <internalNodes>
            0 -1 28 0.0160783269</internalNodes>
          <leafValues>
            -0.233772948 0.694298804</leafValues></_>
        <_>
          <internalNodes>
            0 -1 29 0.111934721</internalNodes>
          <leafValues>
            -0.251563519 0.659778714</leafValues></_>
      </weakClassifiers></_>
    <!-- stage 5 -->
    <_>
      <maxWeakCount>11</maxWeakCount>
      <stageThreshold>-1.48248994</stageThreshold>
      <weakClassifiers>
        <_>
          <internalNodes>
            0 -1 30 -0.0556571707</internalNodes>
          <leafValues>
            0.411552638 -0.792625248</leafValues></_>
        <_>
          <internalNodes>
            0 -1 31 0.00513198273</internalNodes>
          <leafValues>
            -0.402034134 0.525103927</leafValues></_>
        <_>
          <internalNodes>
            0 -1 32 0</internalNodes>
          <leafValues>
            0.368032068 -0.54845953</leafValues></_>
        <_>
          <internalNodes>
            0 -1 33 0.00167543476</internalNodes>
          <leafValues>
            0.250609249 -0.720377922</leafValues></_>
        <_>
          <internalNodes>
            0 -1 34 -0.00819767267</internalNodes>
          <leafValues>
            0.296466321 -0.524108112</leafValues></_>
        <_>
          <internalNodes>
            0 -1 35 -0.0303971134</internalNodes>
          <leafValues>
            0.314523548 -0.528521538</leafValues></_>
        <_>
          <internalNodes>
            0 -1 36 0.0214596614</internalNodes>
          <leafValues>
            -0.860276759 0.17430611</leafValues></_>
        <_>
          <internalNodes>
            0 -1 37 0.0163909625</internalNodes>
          <leafValues>
            -0.373310119 0.423892915</leafValues></_>
        <_>
          <internalNodes>
            0 -1 38 0.0341205895</internalNodes>
          <leafValues>
            -0.379848242 0.400137395</leafValues></_>
        <_>
          <internalNodes>
            0 -1 39 -0.0364171267</internalNodes>
          <leafValues>
            0.81575799 -0.1771027</leafValues></_>
        <_>
          <internalNodes>
            0 -1 40 -0.00455617905</internalNodes>
          <leafValues>
            0.348960429 -0.415539503</leafValues></_>
      </weakClassifiers></_>
    <!-- stage 6 -->
    <_>
      <maxWeakCount>14</maxWeakCount>
      <stageThreshold>-1.37452769</stageThreshold>
      <weakClassifiers>
        <_>
          <internalNodes>
            0 -1 41 -0.0273021702</internalNodes>
          <leafValues>
            0.438003838 -0.456580967</leafValues></_>
        <_>
          <internalNodes>
            0 -1 42 0.12041384</internalNodes>
          <leafValues>
            -0.68305701 0.276809841</leafValues></_>
        <_>
          <internalNodes>
            0 -1 43 -0.0101737622</internalNodes>
          <leafValues>
            -0.828489006 0.171235904</leafValues></_>
        <_>
          <internalNodes>
            0 -1 44 0.0171618387</internalNodes>
          <leafValues>
            -0.29712519 0.559535027</leafValues></_>
        <_>
          <internalNodes>
            0 -1 45 -0.0411851034</internalNodes>
          <leafValues>
            0.750771761 -0.221953809</leafValues></_>
        <_>
          <internalNodes>
            0 -1 46 -0.00595553219</internalNodes>
          <leafValues>
            0.273973972 -0.655196548</leafValues></_>
        <_>
          <internalNodes>
            0 -1 47 0.0803901106</internalNodes>
          <leafValues>
            -0.525935233 0.294734657</leafValues></_>
        <_>
          <internalNodes>
            0 -1 48 -0.00649466505</internalNodes>
          <leafValues>
            0.301935911 -0.458099812</leafValues></_>
        <_>
          <internalNodes>
            0 -1 49 -0.187357247</internalNodes>
          <leafValues>
            0.435736984 -0.291127354</leafValues></_>
        <_>
          <internalNodes>
            0 -1 50 0.000112412439</internalNodes>
          <leafValues>
            -0.465438306 0.277496487</leafValues></_>
        <_>
          <internalNodes>
            0 -1 51 0.0555302463</internalNodes>
          <leafValues>
            -0.468760341 0.250164479</leafValues></_>
        <_>
          <internalNodes>
            0 -1 52 0.0171825308</internalNodes>
          <leafValues>
            -0.226100564 0.658622265</leafValues></_>
        <_>
          <internalNodes>
            0 -1 53 -0.0257196464</internalNodes>
          <leafValues>
            0.629005134 -0.224171773</leafValues></_>
        <_>
          <internalNodes>
            0 -1 54 0.00158821093</internalNodes>
          <leafValues>
            0.235590577 -0.580852568</leafValues></_>
      </weakClassifiers></_>
    <!-- stage 7 -->
    <_>
      <maxWeakCount>16</maxWeakCount>
      <stageThreshold>-1.38227129</stageThreshold>
      <weakClassifiers>
        <_>
          <internalNodes>
            0 -1 55 0.00435517821</internalNodes>
          <leafValues>
            -0.450408608 0.430126429</leafValues></_>
        <_>
          <internalNodes>
            0 -1 56 -0.021479642</internalNodes>
          <leafValues>
            0.369282067 -0.441114426</leafValues></_>
        <_>
          <internalNodes>
            0 -1 57 -0.0143164732</internalNodes>
          <leafValues>
            0.427204043 -0.389896423</leafValues></_>
        <_>
          <internalNodes>
            0 -1 58 -0.00252067344</internalNodes>
          <leafValues>
            0.202158973 -0.696602702</leafValues></_>
        <_>
          <internalNodes>
            0 -1 59 -0.0163808614</internalNodes>
          <leafValues>
            0.278206319 -0.449086607</leafValues></_>
        <_>
          <internalNodes>
            0 -1 60 0.0015290078</internalNodes>
          <leafValues>
            0.192404702 -0.660368383</leafValues></_>
        <_>
          <internalNodes>
            0 -1 61 0.0371195897</internalNodes>
          <leafValues>
            -0.564213455 0.181479126</leafValues></_>
        <_>
          <internalNodes>
            0 -1 62 0.00827365927</internalNodes>
          <leafValues>
            0.142903954 -0.793676436</leafValues></_>
        <_>
          <internalNodes>
            0 -1 63 0.019224558</internalNodes>
          <leafValues>
            -0.334460944 0.394203246</leafValues></_>
        <_>
          <internalNodes>
            0 -1 64 -0.102754995</internalNodes>
          <leafValues>
            0.66879344 -0.173790142</leafValues></_>
        <_>
          <internalNodes>
            0 -1 65 0.0186367016</internalNodes>
          <leafValues>
            -0.203505456 0.543606699</leafValues></_>
        <_>
          <internalNodes>
            0 -1 66 0.00188994547</internalNodes>
          <leafValues>
            0.194780231 -0.633135736</leafValues></_>
        <_>
          <internalNodes>
            0 -1 67 -0.00266441191</internalNodes>
          <leafValues>
            0.392904133 -0.286501616</leafValues></_>
        <_>
          <internalNodes>
            0 -1 68 -0.00738858711</internalNodes>
          <leafValues>
            0.154059574 -0.690519333</leafValues></_>
        <_>
          <internalNodes>
            0 -1 69 0.000342688698</internalNodes>
          <leafValues>
            -0.436434627 0.23971878</leafValues></_>
        <_>
          <internalNodes>
            0 -1 70 -0.0101689808</internalNodes>
          <leafValues>
            -0.795462668 0.11989142</leafValues></_>
      </weakClassifiers></_>
    <!-- stage 8 -->
    <_>
      <maxWeakCount>16</maxWeakCount>
      <stageThreshold>-1.33757734</stageThreshold>
      <weakClassifiers>
        <_>
          <internalNodes>
            0 -1 71 0.00052291411</internalNodes>
          <leafValues>
            0.319072098 -0.691018939</leafValues></_>
        <_>
          <internalNodes>
            0 -1 72 0.00434226217</internalNodes>
          <leafValues>
            -0.618515372 0.310465008</leafValues></_>
        <_>
          <internalNodes>
            0 -1 73 0.0691883415</internalNodes>
          <leafValues>
            -0.860986233 0.181411386</leafValues></_>
        <_>
          <internalNodes>
            0 -1 74 0.00990948267</internalNodes>
          <leafValues>
            -0.291736841 0.585090101</leafValues></_>
        <_>
          <internalNodes>
            0 -1 75 -0.0262571815</internalNodes>
          <leafValues>
            0.292959243 -0.445845395</leafValues></_>
        <_>
          <internalNodes>
            0 -1 76 0.00460406626</internalNodes>
          <leafValues>
            -0.437985182 0.271025211</leafValues></_>
        <_>
          <internalNodes>
            0 -1 77 -0.0229660831</internalNodes>
          <leafValues>
            0.622906744 -0.187018573</leafValues></_>
        <_>
          <internalNodes>
            0 -1 78 0.0152805801</internalNodes>
          <leafValues>
            -0.298721999 0.482702583</leafValues></_>
        <_>
          <internalNodes>
            0 -1 79 -0.000170448591</internalNodes>
          <leafValues>
            -0.547787905 0.194673225</leafValues></_>
        <_>
          <internalNodes>
            0 -1 80 -0.0451344773</internalNodes>
          <leafValues>
            0.296659112 -0.35235551</leafValues></_>
        <_>
          <internalNodes>
            0 -1 81 0.000184210381</internalNodes>
          <leafValues>
            0.222985908 -0.48301959</leafValues></_>
        <_>
          <internalNodes>
            0 -1 82 0.0322585702</internalNodes>
          <leafValues>
            -0.664027512 0.142003715</leafValues></_>
        <_>
          <internalNodes>
            0 -1 83 0.0116157988</internalNodes>
          <leafValues>
            -0.19076547 0.548889518</leafValues></_>
        <_>
          <internalNodes>
            0 -1 84 0.000633592776</internalNodes>
          <leafValues>
            -0.399413079 0.281105399</leafValues></_>
        <_>
          <internalNodes>
            0 -1 85 -0.0784003139</internalNodes>
          <leafValues>
            0.235064626 -0.413223028</leafValues></_>
        <_>
          <internalNodes>
            0 -1 86 0.000206326396</internalNodes>
          <leafValues>
            0.126118422 -0.748622775</leafValues></_>
      </weakClassifiers></_>
    <!-- stage 9 -->
    <_>
      <maxWeakCount>21</maxWeakCount>
      <stageThreshold>-1.55661142</stageThreshold>
      <weakClassifiers>
        <_>
          <internalNodes>
            0 -1 7 -0.0874356255</internalNodes>
          <leafValues>
            0.434412688 -0.382528484</leafValues></_>
        <_>
          <internalNodes>
            0 -1 87 0.0240510404</internalNodes>
          <leafValues>
            -0.306794912 0.482468039</leafValues></_>
        <_>
          <internalNodes>
            0 -1 88 0.22065787</internalNodes>
          <leafValues>
            -0.407404721 0.343334198</leafValues></_>
        <_>
          <internalNodes>
            0 -1 89 -0.00856648758</internalNodes>
          <leafValues>
            -0.774160087 0.149916068</leafValues></_>
        <_>
          <internalNodes>
            0 -1 90 -0.0069348095</internalNodes>
          <leafValues>
            0.15470171 -0.618910491</leafValues></_>
        <_>
          <internalNodes>
            0 -1 91 0.0027382914</internalNodes>
          <leafValues>
            -0.408434391 0.278116465</leafValues></_>
        <_>
          <internalNodes>
            0 -1 92 0.000525723794</internalNodes>
          <leafValues>
            0.224268571 -0.454007089</leafValues></_>
        <_>
          <internalNodes>
            0 -1 93 -0.0161589067</internalNodes>
          <leafValues>
            0.18612358 -0.514577031</leafValues></_>
        <_>
          <internalNodes>
            0 -1 94 -0.0297392309</internalNodes>
          <leafValues>
            0.457169801 -0.232755929</leafValues></_>
        <_>
          <internalNodes>
            0 -1 95 -0.00586088607</internalNodes>
          <leafValues>
            -0.717891574 0.153443068</leafValues></_>
        <_>
          <internalNodes>
            0 -1 96 0.00931106228</internalNodes>
          <leafValues>
            -0.40694198 0.254958123</leafValues></_>
        <_>
          <internalNodes>
            0 -1 97 -0.0465777814</internalNodes>
          <leafValues>
            -0.784058273 0.123325743</leafValues></_>
        <_>
          <internalNodes>
            0 -1 98 -0.000272624195</internalNodes>
          <leafValues>
            0.129263863 -0.664910495</leafValues></_>
        <_>
          <internalNodes>
            0 -1 99 -0.000119640303</internalNodes>
          <leafValues>
            -0.47476086 0.202596471</leafValues></_>
        <_>
          <internalNodes>
            0 -1 100 -6.03024309e-05</internalNodes>
          <leafValues>
            -0.438079566 0.198864266</leafValues></_>
        <_>
          <internalNodes>
            0 -1 101 0.0107280277</internalNodes>
          <leafValues>
            -0.143375322 0.566329718</leafValues></_>
        <_>
          <internalNodes>
            0 -1 102 -0.00059800595</internalNodes>
          <leafValues>
            0.219551936 -0.352571815</leafValues></_>
        <_>
          <internalNodes>
            0 -1 103 0.0191950127</internalNodes>
          <leafValues>
            -0.337876618 0.234270722</leafValues></_>
        <_>
          <internalNodes>
            0 -1 104 0.129971594</internalNodes>
          <leafValues>
            0.0996743739 -0.820834577</leafValues></_>
        <_>
          <internalNodes>
            0 -1 105 -0.0599130169</internalNodes>
          <leafValues>
            0.235723242 -0.343109518</leafValues></_>
        <_>
          <internalNodes>
            0 -1 106 0.0226639174</internalNodes>
          <leafValues>
            -0.207007647 0.435678571</leafValues></_>
      </weakClassifiers></_>
    <!-- stage 10 -->
    <_>
      <maxWeakCount>20</maxWeakCount>
      <stageThreshold>-1.42579746</stageThreshold>
      <weakClassifiers>
        <_>
          <internalNodes>
            0 -1 107 -0.00543268025</internalNodes>
          <leafValues>
            0.324156076 -0.540592909</leafValues></_>
        <_>
          <internalNodes>
            0 -1 108 0.0117840553</internalNodes>
          <leafValues>
            -0.553221226 0.275150657</leafValues></_>
        <_>
          <internalNodes>
            0 -1 109 -0.00257023936</internalNodes>
          <leafValues>
            0.286236644 -0.434780627</leafValues></_>
        <_>
          <internalNodes>
            0 -1 110 0.00402964652</internalNodes>
          <leafValues>
            -0.427923054 0.278906405</leafValues></_>
        <_>
          <internalNodes>
            0 -1 111 0.0205551162</internalNodes>
          <leafValues>
            -0.417793363 0.284427285</leafValues></_>
        <_>
          <internalNodes>
            0 -1 112 0.000160477473</internalNodes>
          <leafValues>
            0.210454062 -0.587855101</leafValues></_>
        <_>
          <internalNodes>
            0 -1 113 -0.0242745392</internalNodes>
          <leafValues>
            -0.71169728 0.132344633</leafValues></_>
        <_>
          <internalNodes>
            0 -1 114 0</internalNodes>
          <leafValues>
            0.227405816 -0.435262054</leafValues></_>
        <_>
          <internalNodes>
            0 -1 112 -0.000203702832</internalNodes>
          <leafValues>
            -0.508649468 0.188887566</leafValues></_>
        <_>
          <internalNodes>
            0 -1 115 -0.0286316499</internalNodes>
          <leafValues>
            0.617816865 -0.175886005</leafValues></_>
        <_>
          <internalNodes>
            0 -1 116 -0.0421905071</internalNodes>
          <leafValues>
            0.564922929 -0.179211617</leafValues></_>
        <_>
          <internalNodes>
            0 -1 117 -0.00695563573</internalNodes>
          <leafValues>
            0.209487543 -0.475282162</leafValues></_>
        <_>
          <internalNodes>
            0 -1 118 0.0884660631</internalNodes>
          <leafValues>
            -0.153171957 0.678718448</leafValues></_>
        <_>
          <internalNodes>
            0 -1 119 -0.0560975745</internalNodes>
          <leafValues>
            0.27108413 -0.358627915</leafValues></_>
        <_>
          <internalNodes>
            0 -1 120 -0.0323026478</internalNodes>
          <leafValues>
            0.293530136 -0.303795487</leafValues></_>
        <_>
          <internalNodes>
            0 -1 121 0.00205084914</internalNodes>
          <leafValues>
            0.105484657 -0.806509137</leafValues></_>
        <_>
          <internalNodes>
            0 -1 122 0.000293903227</internalNodes>
          <leafValues>
            -0.275745481 0.28582266</leafValues></_>
        <_>
          <internalNodes>
            0 -1 123 -0.0247788094</internalNodes>
          <leafValues>
            -0.803952813 0.102753706</leafValues></_>
        <_>
          <internalNodes>
            0 -1 124 -0.0644694418</internalNodes>
          <leafValues>
            0.541042984 -0.193525404</leafValues></_>
        <_>
          <internalNodes>
            0 -1 125 0.0871964544</internalNodes>
          <leafValues>
            -0.272236854 0.479516238</leafValues></_>
      </weakClassifiers></_>
  </stages>
  <features>
    <_>
      <rects>
        <_>
          5 4 7 4 -1</_>
        <_>
          5 6 7 2 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          1 3 15 3 -1</_>
        <_>
          6 3 5 3 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          1 12 11 9 -1</_>
        <_>
          1 15 11 3 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          7 0 10 4 -1</_>
        <_>
          7 2 10 2 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          14 2 4 16 -1</_>
        <_>
          16 2 2 16 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          0 5 4 12 -1</_>
        <_>
          2 5 2 12 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          6 3 4 6 -1</_>
        <_>
          6 6 4 3 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          4 8 12 6 -1</_>
        <_>
          4 10 12 2 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          14 8 4 12 -1</_>
        <_>
          16 8 2 12 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          3 12 12 4 -1</_>
        <_>
          3 14 12 2 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          6 1 7 6 -1</_>
        <_>
          6 3 7 2 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          0 2 8 17 -1</_>
        <_>
          4 2 4 17 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          5 5 10 6 -1</_>
        <_>
          5 7 10 2 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          9 12 6 9 -1</_>
        <_>
          9 15 6 3 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          10 2 8 3 -1</_>
        <_>
          14 2 4 3 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          0 3 4 21 -1</_>
        <_>
          2 3 2 21 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          4 1 9 3 -1</_>
        <_>
          4 2 9 1 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          2 6 14 6 -1</_>
        <_>
          2 8 14 2 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          5 10 9 3 -1</_>
        <_>
          5 11 9 1 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          1 14 10 8 -1</_>
        <_>
          1 14 5 4 2</_>
        <_>
          6 18 5 4 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          2 10 8 6 -1</_>
        <_>
          2 12 8 2 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          1 2 4 8 -1</_>
        <_>
          1 2 2 4 2</_>
        <_>
          3 6 2 4 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          16 0 1 24 -1</_>
        <_>
          16 12 1 12 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          10 14 8 3 -1</_>
        <_>
          14 14 4 3 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          0 6 3 18 -1</_>
        <_>
          0 15 3 9 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          5 5 13 6 -1</_>
        <_>
          5 7 13 2 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          1 9 6 3 -1</_>
        <_>
          1 10 6 1 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          6 17 9 5 -1</_>
        <_>
          9 17 3 5 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          7 10 7 3 -1</_>
        <_>
          7 11 7 1 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          2 11 13 6 -1</_>
        <_>
          2 13 13 2 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          0 3 18 2 -1</_>
        <_>
          6 3 6 2 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          14 13 4 4 -1</_>
        <_>
          14 13 2 2 2</_>
        <_>
          16 15 2 2 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          14 19 2 1 -1</_>
        <_>
          15 19 1 1 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          10 18 5 2 -1</_>
        <_>
          10 19 5 1 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          0 10 4 7 -1</_>
        <_>
          2 10 2 7 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          7 0 8 6 -1</_>
        <_>
          7 2 8 2 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          7 2 4 15 -1</_>
        <_>
          7 7 4 5 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          3 10 10 4 -1</_>
        <_>
          3 12 10 2 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          14 1 4 23 -1</_>
        <_>
          16 1 2 23 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          1 8 12 3 -1</_>
        <_>
          1 9 12 1 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          4 4 6 3 -1</_>
        <_>
          7 4 3 3 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          10 8 5 6 -1</_>
        <_>
          10 10 5 2 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          4 1 11 18 -1</_>
        <_>
          4 7 11 6 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          2 17 12 7 -1</_>
        <_>
          6 17 4 7 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          3 10 11 2 -1</_>
        <_>
          3 11 11 1 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          4 10 14 3 -1</_>
        <_>
          4 11 14 1 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          0 14 12 3 -1</_>
        <_>
          6 14 6 3 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          8 2 10 17 -1</_>
        <_>
          13 2 5 17 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          0 5 4 7 -1</_>
        <_>
          2 5 2 7 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          1 12 16 12 -1</_>
        <_>
          1 16 16 4 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          3 19 4 1 -1</_>
        <_>
          5 19 2 1 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          2 4 13 4 -1</_>
        <_>
          2 6 13 2 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          1 9 15 3 -1</_>
        <_>
          1 10 15 1 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          6 9 9 3 -1</_>
        <_>
          6 10 9 1 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          1 0 1 8 -1</_>
        <_>
          1 4 1 4 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          12 8 6 4 -1</_>
        <_>
          12 8 3 2 2</_>
        <_>
          15 10 3 2 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          14 10 3 10 -1</_>
        <_>
          14 15 3 5 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          3 1 14 3 -1</_>
        <_>
          3 2 14 1 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          0 14 6 3 -1</_>
        <_>
          3 14 3 3 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          12 1 6 12 -1</_>
        <_>
          12 1 3 6 2</_>
        <_>
          15 7 3 6 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          4 18 4 2 -1</_>
        <_>
          4 19 4 1 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          0 5 11 6 -1</_>
        <_>
          0 7 11 2 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          4 9 3 15 -1</_>
        <_>
          4 14 3 5 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          1 1 4 22 -1</_>
        <_>
          1 1 2 11 2</_>
        <_>
          3 12 2 11 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          4 9 12 6 -1</_>
        <_>
          4 11 12 2 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          1 10 13 3 -1</_>
        <_>
          1 11 13 1 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          16 0 1 8 -1</_>
        <_>
          16 4 1 4 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          6 4 4 2 -1</_>
        <_>
          8 4 2 2 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          0 15 18 2 -1</_>
        <_>
          6 15 6 2 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          2 19 6 1 -1</_>
        <_>
          5 19 3 1 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          3 17 11 4 -1</_>
        <_>
          3 19 11 2 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          5 6 2 9 -1</_>
        <_>
          5 9 2 3 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          8 4 6 3 -1</_>
        <_>
          11 4 3 3 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          4 2 11 15 -1</_>
        <_>
          4 7 11 5 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          13 0 4 4 -1</_>
        <_>
          13 0 2 2 2</_>
        <_>
          15 2 2 2 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          0 0 2 24 -1</_>
        <_>
          0 12 2 12 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          12 9 6 3 -1</_>
        <_>
          15 9 3 3 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          6 10 7 3 -1</_>
        <_>
          6 11 7 1 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          2 10 16 2 -1</_>
        <_>
          2 11 16 1 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          11 20 3 1 -1</_>
        <_>
          12 20 1 1 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          9 12 5 12 -1</_>
        <_>
          9 16 5 4 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          12 19 1 2 -1</_>
        <_>
          12 20 1 1 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          7 3 7 6 -1</_>
        <_>
          7 6 7 3 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          8 9 8 3 -1</_>
        <_>
          8 10 8 1 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          2 18 12 1 -1</_>
        <_>
          6 18 4 1 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          0 3 10 14 -1</_>
        <_>
          5 3 5 14 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          6 0 1 2 -1</_>
        <_>
          6 1 1 1 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          0 2 6 6 -1</_>
        <_>
          0 2 3 3 2</_>
        <_>
          3 5 3 3 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          1 2 13 18 -1</_>
        <_>
          1 8 13 6 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          7 17 9 6 -1</_>
        <_>
          10 17 3 6 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          8 0 3 4 -1</_>
        <_>
          8 2 3 2 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          8 2 4 5 -1</_>
        <_>
          10 2 2 5 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          8 18 8 3 -1</_>
        <_>
          8 19 8 1 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          0 11 10 6 -1</_>
        <_>
          5 11 5 6 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          8 7 3 6 -1</_>
        <_>
          8 9 3 2 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          12 3 2 15 -1</_>
        <_>
          12 8 2 5 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          14 5 4 9 -1</_>
        <_>
          16 5 2 9 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          10 8 4 8 -1</_>
        <_>
          10 12 4 4 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          4 7 3 10 -1</_>
        <_>
          4 12 3 5 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          3 19 3 2 -1</_>
        <_>
          4 19 1 2 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          5 20 6 1 -1</_>
        <_>
          7 20 2 1 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          12 4 6 3 -1</_>
        <_>
          12 5 6 1 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          12 15 4 4 -1</_>
        <_>
          12 15 2 2 2</_>
        <_>
          14 17 2 2 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          5 16 6 8 -1</_>
        <_>
          5 20 6 4 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          9 14 9 10 -1</_>
        <_>
          9 19 9 5 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          8 0 3 9 -1</_>
        <_>
          8 3 3 3 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          1 10 17 3 -1</_>
        <_>
          1 11 17 1 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          3 13 2 4 -1</_>
        <_>
          3 15 2 2 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          13 5 3 6 -1</_>
        <_>
          13 7 3 2 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          6 1 4 6 -1</_>
        <_>
          8 1 2 6 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          14 9 4 3 -1</_>
        <_>
          16 9 2 3 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          0 2 6 8 -1</_>
        <_>
          0 2 3 4 2</_>
        <_>
          3 6 3 4 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          3 18 1 2 -1</_>
        <_>
          3 19 1 1 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          12 5 3 12 -1</_>
        <_>
          12 9 3 4 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          13 20 2 1 -1</_>
        <_>
          14 20 1 1 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          3 10 8 3 -1</_>
        <_>
          3 11 8 1 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          3 9 11 3 -1</_>
        <_>
          3 10 11 1 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          0 7 4 13 -1</_>
        <_>
          2 7 2 13 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          4 1 9 6 -1</_>
        <_>
          4 4 9 3 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          1 0 11 6 -1</_>
        <_>
          1 3 11 3 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          15 2 2 20 -1</_>
        <_>
          15 12 2 10 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          11 19 3 5 -1</_>
        <_>
          12 19 1 5 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          2 17 2 5 -1</_>
        <_>
          3 17 1 5 2</_>
      </rects></_>
    <_>
      <rects>
        <_>
          12 6 2 12 -1</_>
        <_>
          12 10 2 4 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          4 9 11 6 -1</_>
        <_>
          4 11 11 2 3</_>
      </rects></_>
    <_>
      <rects>
        <_>
          1 9 14 6 -1</_>
        <_>
          1 11 14 2 3</_>
      </rects></_>
  </features>
</cascade>
</opencv_storage>
